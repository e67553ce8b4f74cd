//! What the kernel keeps of a leg ([`Prepared`]): its constants ([`Consts`]), its drives, its
//! profiles and its state at the start ([`State`]), each a struct of lanes (`layout`), built
//! once when the leg is validated.

use super::drive::{Drive, sign};
use super::layout::lane_struct;
use crate::model::genome::Profile;
use crate::model::kinematics;
use crate::model::lanes;
use crate::model::params::G;
use crate::model::robot::Robot;

lane_struct! {
    /// What the loop needs of one leg, besides its profiles.
    Consts {
        /// Foot offset x_f0, m.
        x_f0,
        /// Thigh and shank lengths, m.
        l_t, l_s,
        /// 0.5/l_t (the centred kinematics of equal links).
        half_inv_l,
        /// The rest of [`kinematics::EqualOffset`]: x_f0², −x_f0·(0.5/l_t), (0.5/l_t)²,
        /// 1 − (0.5/l_t)²·x_f0².
        x_f2, neg_x_f_h, half_inv_l2, one_minus_h2_x_f2,
        /// The rest of [`kinematics::Links`]: l_t² − l_s², 0.5/l_s, 1/l_t, 1/l_s,
        /// 1/(l_t + l_s), |l_t − l_s|.
        link_k, half_inv_ls, inv_lt, inv_ls, inv_total, link_gap,
        /// Δt, s.
        dt,
        /// The last step index before a timeout (t_max/Δt), as a float (exact).
        last_step,
        /// μ, Ψ_min, θ_max, θ_min.
        mu, psi_min, theta_max, theta_min,
        /// The knee stop and the thigh's limit as the equal-link offset pose compares them
        /// (see the loop): (1 − cos Ψ_min)/2, cos θ_max, sin θ_max.
        stop_c2, cos_theta_max, sin_theta_max,
        /// The knee stop and the shank's limit as the centred pose compares them, on γ = θ_t
        /// (see the loop): [`kinematics::centred_stop_gamma`], −θ_min.
        stop_gamma, neg_theta_min,
        /// Knee spring K_s, N·m/rad.
        k_s,
        /// Hip spring K_t, N·m/rad (unused for the rigid hip).
        k_t,
        /// Body mass, kg.
        body_mass,
        /// m_b·g, N.
        weight,
        /// n_h²·B_h.
        n2_b,
        /// Products of the rigid hip's constants, hoisted out of the loop (each the same
        /// rounding as in the loop): η_f·n_h²·J_h, η_b·n_h²·J_h (of 1/M, both directions),
        /// η_f·n_h, η_b·n_h, J_h·n_h, −n_h²·J_h.
        eta_n2_j_forward, eta_n2_j_back, eta_n_forward, eta_n_back, j_n, neg_n2_j,
        /// Whether the amplifier regenerates (the electrical energy sums P, not max(P, 0)):
        /// a mask kept as a lane ([`Real::mask_of`](lanes::Real::mask_of)).
        regen,
    }
}

lane_struct! {
    /// The state of §4 with the running totals and the commanded currents.
    State {
        y, y_dot, theta_k, omega_k,
        /// θ_h, ω_h: unused for the rigid hip.
        theta_h, omega_h,
        /// The step index k, as a float (exact).
        k,
        y_min, slip, stop, thigh, shank, energy,
        /// Σ of the electrical power drawn (no regeneration) and of the copper loss over the
        /// steps (× Δt at the end: energies), and the peak power ("Energy and power" in
        /// `docs/model.md`).
        elec, copper, peak,
        /// The commanded currents, and the time of the next current step of either motor (∞
        /// after the last of both).
        i_h_cmd, i_k_cmd, next,
        /// sign(i_h_cmd), sign(i_k_cmd): 1, −1 or 0 ([`sign`]).
        sign_h, sign_k,
    }
}

/// Everything the kernel keeps of a leg ([`crate::model::Leg`]), and all it reads of one.
#[derive(Debug, Clone)]
pub(crate) struct Prepared {
    pub(crate) consts: Consts<f64>,
    pub(crate) hip: Drive<f64>,
    pub(crate) knee: Drive<f64>,
    pub(crate) initial: State<f64>,
    /// The current profiles of the hip and the knee.
    pub(crate) hip_profile: Profile,
    pub(crate) knee_profile: Profile,
}

impl Consts<f64> {
    /// A leg's constants; n_h²·J and n_h²·B come from its hip drive.
    pub(crate) fn new(x_f0: f64, k_s: f64, k_t: f64, robot: &Robot, hip: &Drive<f64>) -> Self {
        let links = kinematics::Links::new(robot.l_t, robot.l_s);
        let equal = kinematics::EqualOffset::new(robot.l_t, x_f0);
        let n2_j = hip.ratio * hip.ratio * hip.inertia;
        Consts {
            link_k: links.k,
            half_inv_ls: links.half_inv_ls,
            inv_lt: links.inv_lt,
            inv_ls: links.inv_ls,
            inv_total: links.inv_total,
            link_gap: links.gap,
            x_f0,
            l_t: robot.l_t,
            l_s: robot.l_s,
            half_inv_l: equal.h,
            x_f2: equal.x_f2,
            neg_x_f_h: equal.neg_x_f_h,
            half_inv_l2: equal.h2,
            one_minus_h2_x_f2: equal.one_minus_h2_x_f2,
            dt: robot.dt,
            last_step: f64::from(robot.steps()),
            mu: robot.mu,
            psi_min: robot.psi_min,
            theta_max: robot.theta_max,
            theta_min: robot.theta_min,
            stop_c2: kinematics::knee_stop_c2(robot.psi_min),
            stop_gamma: kinematics::centred_stop_gamma(robot.psi_min),
            neg_theta_min: -robot.theta_min,
            cos_theta_max: robot.theta_max.cos(),
            sin_theta_max: robot.theta_max.sin(),
            k_s,
            k_t,
            body_mass: robot.m_b,
            weight: robot.m_b * G,
            n2_b: hip.ratio * hip.ratio * hip.damping,
            eta_n2_j_forward: hip.eta_forward * n2_j,
            eta_n2_j_back: hip.eta_back * n2_j,
            eta_n_forward: hip.eta_forward * hip.ratio,
            eta_n_back: hip.eta_back * hip.ratio,
            j_n: hip.inertia * hip.ratio,
            neg_n2_j: -n2_j,
            regen: if robot.regeneration {
                lanes::TRUE_LANE
            } else {
                0.0
            },
        }
    }
}

impl State<f64> {
    /// The state at k = 0: at rest at (y_b0, θ_k0, θ_h0), the profiles at their first current.
    pub(crate) fn initial(
        y_b0: f64,
        theta_k0: f64,
        theta_h0: f64,
        hip: &Profile,
        knee: &Profile,
    ) -> Self {
        let first = |times: &[f64]| times.first().copied().unwrap_or(f64::INFINITY);
        State {
            y: y_b0,
            y_dot: 0.0,
            theta_k: theta_k0,
            omega_k: 0.0,
            theta_h: theta_h0,
            omega_h: 0.0,
            k: 0.0,
            y_min: f64::INFINITY,
            slip: 0.0,
            stop: 0.0,
            thigh: 0.0,
            shank: 0.0,
            energy: 0.0,
            elec: 0.0,
            copper: 0.0,
            peak: 0.0,
            i_h_cmd: hip.currents[0],
            i_k_cmd: knee.currents[0],
            sign_h: sign(hip.currents[0]),
            sign_k: sign(knee.currents[0]),
            next: first(&hip.times).min(first(&knee.times)),
        }
    }
}
