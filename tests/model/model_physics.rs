//! The model's physics checked against independent computations: kinematic derivatives
//! against finite differences, ground forces against J⁻ᵀτ from nalgebra, the trig-free centred
//! path against the general one, energy conservation of the lossless leg, the obvious
//! monotonicities of a jump, and genome validation (`docs/model.md`, §2–7).

use evojump::model::kinematics::{self, Pose};
use evojump::model::params::{C_COLLAPSE, C_EXTENDED, DT, G, L, T_MAX};
use evojump::model::{EndReason, Genome, Jump, Leg, Robot, Sample, Trajectory, Variant, simulate};
use nalgebra::{Matrix2, Vector2};

use crate::support::numeric::{
    FD_TOLERANCE, assert_close, central_difference, jump_numbers, lossless,
};

// ---------------------------------------------------------------------------------------------
// Shared helpers.

/// The crouch genome of Table III (full current from t = 0) at another initial height.
fn crouch(y_b0: f64) -> Genome {
    Genome {
        i_h: Some(vec![-7.5]),
        i_k: Some(vec![12.0]),
        ..Genome::prototype(y_b0)
    }
}

/// The catapult genome of Table IV.
fn catapult() -> Genome {
    Genome {
        i_h: Some(vec![1.47, -7.5]),
        t_h: vec![0.099],
        i_k: Some(vec![9.77, 12.0]),
        t_k: vec![0.103],
        ..Genome::prototype(0.127)
    }
}

/// Every floating-point output of a jump, as bits, so that "identical" means identical.
fn jump_bits(jump: &Jump) -> (EndReason, [u64; 10]) {
    (jump.end_reason, jump_numbers(jump).map(f64::to_bits))
}

// ---------------------------------------------------------------------------------------------
// Kinematics: α, β, α' against central finite differences of θ_t(y), θ_s(y), α(y).

/// Checks one pose function (`pose(x_f, ·)` or `pose_centred`) at height `y`: the angles close
/// the kinematic chain on (−x_f, y) with the knee bent forwards (θ_t > θ_s), and α, β, α' are
/// the y-derivatives of θ_t, θ_s, α.
fn check_derivatives(label: &str, x_f: f64, y: f64, pose_at: impl Fn(f64) -> Pose) {
    let what = |name: &str| format!("{label} at x_f = {x_f}, y = {y}: {name}");
    let pose = pose_at(y);
    let (sin_t, cos_t) = pose.theta_t.sin_cos();
    let (sin_s, cos_s) = pose.theta_s.sin_cos();
    assert_close(&what("hip x − foot x"), L * (sin_t + sin_s), -x_f, 1e-12, L);
    assert_close(&what("hip y − foot y"), L * (cos_t + cos_s), y, 1e-12, L);
    assert!(
        pose.theta_t > pose.theta_s,
        "{}",
        what("knee bends forwards")
    );
    assert_close(
        &what("Ψ"),
        pose.psi,
        std::f64::consts::PI - (pose.theta_t - pose.theta_s),
        1e-12,
        1.0,
    );

    let theta_t = central_difference(|y| pose_at(y).theta_t, y);
    let theta_s = central_difference(|y| pose_at(y).theta_s, y);
    let alpha = central_difference(|y| pose_at(y).alpha, y);
    assert_close(
        &what("α = ∂θ_t/∂y"),
        pose.alpha,
        theta_t,
        FD_TOLERANCE,
        1e-3,
    );
    assert_close(&what("β = ∂θ_s/∂y"), pose.beta, theta_s, FD_TOLERANCE, 1e-3);
    assert_close(
        &what("α' = ∂α/∂y"),
        pose.alpha_prime,
        alpha,
        FD_TOLERANCE,
        1e-3,
    );
}

fn check_kinematics(x_f: f64, y: f64) {
    check_derivatives("pose", x_f, y, |y| kinematics::pose(x_f, y).unwrap());
    if x_f == 0.0 {
        check_derivatives("pose_centred", x_f, y, |y| {
            kinematics::pose_centred(y).unwrap()
        });
    }
}

#[test]
fn alpha_beta_and_alpha_prime_are_the_derivatives_of_the_joint_angles() {
    for y in [0.03, 0.08, 0.119, 0.16, 0.2, 0.24, 0.265] {
        check_kinematics(0.0, y);
    }
    for y in [0.05, 0.12, 0.2, 0.25] {
        check_kinematics(0.03, y);
        check_kinematics(-0.03, y);
    }
    for y in [0.05, 0.12, 0.2, 0.22] {
        check_kinematics(0.1, y);
        check_kinematics(-0.1, y);
    }
    check_kinematics(0.2, 0.1);
    check_kinematics(-0.2, 0.1);
}

// ---------------------------------------------------------------------------------------------
// Ground forces: Pose::f_y/f_x against f = J⁻ᵀτ solved by nalgebra.
//
// J = ∂(hip − foot)/∂(θ_t, θ_s) maps joint rates to the hip's velocity relative to the fixed
// foot. From hip − foot = l·(sin θ_t + sin θ_s, cos θ_t + cos θ_s):
//
//     J = l·[  cos θ_t   cos θ_s ]
//           [ −sin θ_t  −sin θ_s ]
//
// With massless links the joint power τ_t·θ̇_t + τ_s·θ̇_s all reaches the body, where the leg
// pushes with the force f (equal to the ground reaction on the foot): τᵀθ̇ = fᵀ·(J·θ̇) for every
// θ̇, hence τ = Jᵀf and f = J⁻ᵀτ, with f = (f_x, f_y) in the (x, y) axes of hip − foot. Its y
// row is (∂θ_t/∂y, ∂θ_s/∂y) = (α, β), which is Eq. 5; so this is the same sign convention as
// the spec, derived from the chain's geometry only and inverted numerically.

fn check_forces(x_f: f64, y: f64, tau_t: f64, tau_s: f64) {
    let mut poses = vec![("pose", kinematics::pose(x_f, y).unwrap())];
    if x_f == 0.0 {
        poses.push(("pose_centred", kinematics::pose_centred(y).unwrap()));
    }
    for (label, pose) in poses {
        let (sin_t, cos_t) = pose.theta_t.sin_cos();
        let (sin_s, cos_s) = pose.theta_s.sin_cos();
        let jacobian = Matrix2::new(L * cos_t, L * cos_s, -L * sin_t, -L * sin_s);
        let inverse_transpose = jacobian.transpose().try_inverse().unwrap();
        let force = inverse_transpose * Vector2::new(tau_t, tau_s);
        // The products α·τ_t and β·τ_s can cancel; measure the error against their size.
        let scale = inverse_transpose.abs().max() * tau_t.abs().max(tau_s.abs());
        let what =
            |name: &str| format!("{label} at x_f = {x_f}, y = {y}, τ = ({tau_t}, {tau_s}): {name}");
        for (name, actual, expected) in [
            ("f_x", pose.f_x(tau_t, tau_s), force.x),
            ("f_y", pose.f_y(tau_t, tau_s), force.y),
        ] {
            assert!(
                (actual - expected).abs() <= 1e-12 * scale,
                "{}: got {actual:e}, J⁻ᵀτ gives {expected:e}",
                what(name)
            );
        }
    }
}

#[test]
fn ground_forces_are_the_inverse_jacobian_transpose_of_the_joint_torques() {
    for (tau_t, tau_s) in [
        (1.0, 0.0),
        (0.0, 1.0),
        (-3.0, 7.5),
        (12.0, 12.0),
        (-20.0, -2.5),
    ] {
        for y in [0.05, 0.119, 0.2, 0.26] {
            check_forces(0.0, y, tau_t, tau_s);
        }
        for (x_f, y) in [
            (0.03, 0.12),
            (-0.03, 0.2),
            (0.1, 0.15),
            (-0.1, 0.22),
            (0.2, 0.1),
        ] {
            check_forces(x_f, y, tau_t, tau_s);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The trig-free centred path equals the general path at x_f = 0.

// Both paths see the same y but round c = y/2l differently (y/(2l) against y·(0.5/l), an ulp
// apart) and then evaluate different formulas, so they may differ by a few ulps of c carried
// through each field's condition number κ with respect to c. In the bulk of the range that is
// far below the 1e-12 asked for; it exceeds it only at the two ends:
// - near full extension, s = √(1 − c²) → 0: acos has κ = c/(s·γ) ≈ 1/s², α ∝ 1/s has
//   κ = c²/s², α' ∝ c/s³ has κ = 1 + 3c²/s² (up to 1.5e4 at c = 1 − 10⁻⁴);
// - near collapse, c → 0: the general α' = −(α²·C_d + β²)/S cancels as C_d → −1, with
//   κ = (1 + |C_d|)/(1 + C_d) ≈ 1/c² (10⁶ at c = 10⁻³); the centred α' = −α²·c/s does not.
// The tolerance is therefore max(1e-12, 4ε·κ).

fn check_centred_equals_general(y: f64) {
    let general = kinematics::pose(0.0, y).unwrap();
    let centred = kinematics::pose_centred(y).unwrap();
    let c = y / (2.0 * L);
    let s2 = 1.0 - c * c;
    let gamma = c.acos();
    let cos_d = (general.theta_t - general.theta_s).cos();
    let kappa_acos = c / (s2.sqrt() * gamma);
    let kappa_alpha = c * c / s2;
    let kappa_alpha_prime = 1.0 + 3.0 * c * c / s2 + (1.0 + cos_d.abs()) / (1.0 + cos_d).abs();
    let fields = |pose: &Pose| {
        [
            ("θ_t", pose.theta_t, kappa_acos),
            ("θ_s", pose.theta_s, kappa_acos),
            ("Ψ", pose.psi, 1.0),
            ("α", pose.alpha, kappa_alpha),
            ("β", pose.beta, kappa_alpha),
            ("α'", pose.alpha_prime, kappa_alpha_prime),
            ("f_x/τ_t", pose.fx_t, 1.0),
            ("f_x/τ_s", pose.fx_s, 1.0),
        ]
    };
    for ((name, expected, kappa), (_, actual, _)) in
        fields(&general).into_iter().zip(fields(&centred))
    {
        let tolerance = 1e-12_f64.max(4.0 * f64::EPSILON * kappa);
        assert_close(
            &format!("y = {y} (c = {c}): {name}"),
            actual,
            expected,
            tolerance,
            0.0,
        );
    }
}

#[test]
fn centred_pose_equals_general_pose_at_zero_foot_offset_to_rounding() {
    // 2001 heights across the whole valid range of c = y/2l, ends included.
    let (low, high) = (C_COLLAPSE * 1.000_001, C_EXTENDED * 0.999_999);
    for k in 0..=2000 {
        let c = low + (high - low) * f64::from(k) / 2000.0;
        check_centred_equals_general(2.0 * L * c);
    }
    for y in [0.119, 0.127, 0.13, 0.267, 0.27] {
        check_centred_equals_general(y);
    }
}

#[test]
fn centred_and_general_poses_agree_on_which_states_are_invalid() {
    for y in [0.0, -0.1, f64::NAN, 1e-4, 2.0 * L, 0.3, f64::INFINITY] {
        assert_eq!(
            kinematics::pose(0.0, y).map(|_| ()),
            kinematics::pose_centred(y).map(|_| ()),
            "y = {y}"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// Energy: the unpowered, lossless leg conserves its mechanical energy up to Euler's error.
//
// With η_f = η_b = 1, B = 0 and zero commanded current (checked: the realised currents stay 0,
// the back-EMF never reaches V_max), the stance is a conservative system in the state
// x = (y, ẏ, θ_k, ω_k) (+ θ_h, ω_h for a hip SEA) with the energy
//
//   E = ½·m·ẏ² + m·g·y + ½·K_s·(θ_k − θ_s)² + ½·J_k·(n_k·ω_k)²
//       + ½·J_h·(n_h·α·ẏ)²                                   (rigid hip, θ̇_t = α·ẏ)
//       or ½·K_t·(θ_h − θ_t)² + ½·J_h·(n_h·ω_h)²             (hip SEA)
//
// (Eq. 8 is exactly Lagrange's equation of this E: d/dt(M·ẏ) − ½·M'·ẏ² = β·τ_s − m·g with
// M = m + J_h·n_h²·α², M' = 2·J_h·n_h²·α·α', which gives the C = −n_h²·J·α' term.)
//
// One explicit Euler step is x_{n+1} = x_n + Δt·f(x_n), a straight line in state space, so
// with e(h) = E(x_n + h·f(x_n)) Taylor's theorem gives exactly
//
//   E_{n+1} − E_n = Δt·e'(0) + ½·Δt²·e''(0) + (1/6)·Δt³·e'''(ξ),   0 < ξ < Δt,
//
// and e'(0) = ∇E·f = dE/dt = 0 for a conservative f. The drift is second order per step,
// first order in total, and its leading term is computable from the trajectory alone. Along the
// straight line y, θ_k, θ_h move with ẏ, ω_k, ω_h and ẏ, ω_k, ω_h with ÿ, ω̇_k, ω̇_h, so
//
//   e''(0) = m·ÿ² + J_k·n_k²·ω̇_k² + K_s·(ω_k − β·ẏ)² − τ_s·β'·ẏ²
//            + J_h·n_h²·((α'² + α·α'')·ẏ⁴ + 4·α·α'·ẏ²·ÿ + α²·ÿ²)    (rigid hip)
//            or J_h·n_h²·ω̇_h² + K_t·(ω_h − α·ẏ)² − τ_t·α'·ẏ²        (hip SEA)
//
// (gravity is linear in y and contributes nothing). With the foot under the hip, c = y/2l and
// s = √(1 − c²): α = −1/(2l·s), β = −α, α' = −c/(4l²·s³), β' = −α', α'' = −(1 + 2c²)/(8l³·s⁵).
//
// The predicted drift is D₂ = Σ ½·Δt²·e''_n. Each further derivative along the flow brings a
// factor of the fastest rate ω_max of the motion, so the remainder is a fraction of about
// Δt·ω_max/3 of D₂: ≲ 0.3 % for the cases here (ω_max ≲ 100 rad/s; the stiffest knee mode is
// √(K_s/(J_k·n_k²)) = √(200/(9.44e-6·66²)) ≈ 70 rad/s). Rounding adds only ~N·ε·E ≈ 1e-11 J.
// So the bound is: the observed drift lies in [0.99, 1.01]·D₂.
//
// Numerically (`cargo test --test model_physics -- --nocapture` prints them), E_0 is 5.8–9.9 J,
// D₂ is 1.5–3.9 mJ over 580–2600 steps, and the observed drift matches D₂ to ~1e-4. Both ends
// of the bound bite: the first-order term catches any non-conservative error in the dynamics
// (flipping the sign of the small Coriolis term C of Eq. 10 turns +2.4 mJ into −1.6 mJ in the
// first case), and a scheme better than explicit Euler would come out far below 0.99·D₂.

/// Geometry of the centred leg at height y: (α, β, α', β', α'').
fn centred_derivatives(y: f64) -> (f64, f64, f64, f64, f64) {
    let c = y / (2.0 * L);
    let s = (1.0 - c * c).sqrt();
    let alpha = -1.0 / (2.0 * L * s);
    let alpha_prime = -c / (4.0 * L * L * s.powi(3));
    let alpha_second = -(1.0 + 2.0 * c * c) / (8.0 * L.powi(3) * s.powi(5));
    (alpha, -alpha, alpha_prime, -alpha_prime, alpha_second)
}

/// One lossless, unpowered stance.
struct EnergyCase {
    y_b0: f64,
    rho: u8,
    n_h: f64,
    n_k: f64,
    k_s: f64,
    k_t: f64,
}

/// The Euler state of one step, recovered from consecutive samples: the recorded state at t_n
/// and the rates that the Euler update applied to it (exact, since x_{n+1} − x_n = Δt·f_n).
struct Step {
    sample: Sample,
    omega_k: f64,
    omega_h: f64,
    y_ddot: f64,
    omega_k_dot: f64,
    omega_h_dot: f64,
}

fn check_energy(case: EnergyCase) {
    let plant = Robot {
        knee_motor: lossless(Robot::PROTOTYPE.knee_motor),
        hip_motor: lossless(Robot::PROTOTYPE.hip_motor),
        hip_sea_motor: lossless(Robot::PROTOTYPE.hip_sea_motor),
        ..Robot::PROTOTYPE
    };
    let genome = Genome {
        i_h: Some(vec![0.0]),
        i_k: Some(vec![0.0]),
        rho: case.rho,
        n_h: case.n_h,
        n_k: case.n_k,
        k_s: case.k_s,
        k_t: case.k_t,
        ..Genome::prototype(case.y_b0)
    };
    let sea = case.rho == 1;
    let leg = Leg::with_robot(&genome, Variant::Default, &plant).unwrap();
    let mut trajectory = Trajectory::every(1);
    let jump = leg.simulate_with(&mut trajectory);
    let samples = &trajectory.samples;
    let label = format!(
        "y_b0 = {}, rho = {}, n_h = {}, n_k = {}, K_s = {}, K_t = {} ({:?} at {} s)",
        case.y_b0,
        case.rho,
        case.n_h,
        case.n_k,
        case.k_s,
        case.k_t,
        jump.end_reason,
        jump.end_time_s
    );
    assert!(samples.len() > 500, "{label}: only {} steps", samples.len());
    assert!(
        samples.iter().all(|s| s.i_h == 0.0 && s.i_k == 0.0),
        "{label}: the motors must stay unpowered"
    );

    let m = plant.m_b;
    let (j_h, j_k) = (plant.hip(case.rho).inertia, plant.knee_motor.inertia);
    let (n_h, n_k) = (case.n_h, case.n_k);
    let rate = |next: f64, now: f64| (next - now) / DT;
    let steps: Vec<Step> = samples
        .windows(3)
        .map(|w| {
            let omega_k = rate(w[1].theta_k, w[0].theta_k);
            let omega_h = rate(w[1].theta_h, w[0].theta_h);
            Step {
                sample: w[0],
                omega_k,
                omega_h,
                y_ddot: rate(w[1].y_dot, w[0].y_dot),
                omega_k_dot: rate(rate(w[2].theta_k, w[1].theta_k), omega_k),
                omega_h_dot: rate(rate(w[2].theta_h, w[1].theta_h), omega_h),
            }
        })
        .collect();
    let energy = |step: &Step| {
        let s = &step.sample;
        let (alpha, ..) = centred_derivatives(s.y);
        let hip = if sea {
            0.5 * case.k_t * (s.theta_h - s.theta_t).powi(2)
                + 0.5 * j_h * (n_h * step.omega_h).powi(2)
        } else {
            0.5 * j_h * (n_h * alpha * s.y_dot).powi(2)
        };
        0.5 * m * s.y_dot.powi(2)
            + m * G * s.y
            + 0.5 * case.k_s * (s.theta_k - s.theta_s).powi(2)
            + 0.5 * j_k * (n_k * step.omega_k).powi(2)
            + hip
    };
    let second_derivative = |step: &Step| {
        let s = &step.sample;
        let (alpha, beta, alpha_prime, beta_prime, alpha_second) = centred_derivatives(s.y);
        let (y_dot, y_ddot) = (s.y_dot, step.y_ddot);
        let hip = if sea {
            let tau_t = case.k_t * (s.theta_h - s.theta_t);
            j_h * n_h * n_h * step.omega_h_dot.powi(2)
                + case.k_t * (step.omega_h - alpha * y_dot).powi(2)
                - tau_t * alpha_prime * y_dot * y_dot
        } else {
            j_h * n_h
                * n_h
                * ((alpha_prime.powi(2) + alpha * alpha_second) * y_dot.powi(4)
                    + 4.0 * alpha * alpha_prime * y_dot * y_dot * y_ddot
                    + alpha * alpha * y_ddot * y_ddot)
        };
        m * y_ddot * y_ddot
            + j_k * n_k * n_k * step.omega_k_dot.powi(2)
            + case.k_s * (step.omega_k - beta * y_dot).powi(2)
            - s.tau_s * beta_prime * y_dot * y_dot
            + hip
    };
    // The sample's τ_s is the model's own K_s·(θ_k − θ_s); it must be the spring's torque.
    for step in &steps {
        let s = &step.sample;
        assert_close(
            &format!("{label}: τ_s at t = {}", s.t),
            s.tau_s,
            case.k_s * (s.theta_k - s.theta_s),
            1e-12,
            1e-9,
        );
    }

    // Energies E_0 … E_{N}: the last step n uses x_{n+1}, whose E needs x_{n+2} (for ω_k).
    let (first, last) = (&steps[0], &steps[steps.len() - 1]);
    let initial = energy(first);
    let observed = energy(last) - initial;
    let predicted: f64 = steps[..steps.len() - 1]
        .iter()
        .map(|step| 0.5 * DT * DT * second_derivative(step))
        .sum();
    println!(
        "{label}: E_0 = {initial:.6} J, {} steps, predicted Euler drift D₂ = {predicted:.4e} J, observed {observed:.4e} J",
        steps.len() - 1
    );
    assert!(
        predicted > 0.0,
        "{label}: D₂ = {predicted:e} J should be positive"
    );
    assert!(
        (0.99 * predicted..=1.01 * predicted).contains(&observed),
        "{label}: observed drift {observed:e} J outside [0.99, 1.01]·D₂ with D₂ = {predicted:e} J"
    );
}

#[test]
fn unpowered_lossless_stance_conserves_energy_within_the_euler_error_bound() {
    let rigid = |y_b0, k_s| EnergyCase {
        y_b0,
        rho: 0,
        n_h: 33.0,
        n_k: 66.0,
        k_s,
        k_t: 0.0,
    };
    check_energy(rigid(0.2, 16.54));
    check_energy(rigid(0.13, 16.54));
    check_energy(rigid(0.25, 200.0));
    check_energy(EnergyCase {
        y_b0: 0.2,
        rho: 1,
        n_h: 77.62,
        n_k: 77.51,
        k_s: 54.74,
        k_t: 54.54,
    });
}

// ---------------------------------------------------------------------------------------------
// Monotonicity: a heavier body jumps lower, more knee current jumps higher.

/// Heights of a liftoff for each input, which must move in `direction` (+1 up, −1 down).
fn check_monotone(label: &str, inputs: &[f64], direction: f64, height_of: impl Fn(f64) -> Jump) {
    let heights: Vec<f64> = inputs
        .iter()
        .map(|&input| {
            let jump = height_of(input);
            assert_eq!(jump.end_reason, EndReason::Liftoff, "{label} = {input}");
            jump.height_m
        })
        .collect();
    for (pair, inputs) in heights.windows(2).zip(inputs.windows(2)) {
        assert!(
            direction * (pair[1] - pair[0]) > 1e-3,
            "{label} {} → {}: height {} → {} (all: {heights:?})",
            inputs[0],
            inputs[1],
            pair[0],
            pair[1]
        );
    }
}

#[test]
fn a_heavier_body_jumps_lower() {
    check_monotone(
        "body mass (kg)",
        &[3.0, 4.019, 5.0, 6.0],
        -1.0,
        |body_mass| {
            let plant = Robot {
                m_b: body_mass,
                ..Robot::PROTOTYPE
            };
            Leg::with_robot(&crouch(0.119), Variant::Default, &plant)
                .unwrap()
                .simulate()
        },
    );
}

#[test]
fn more_knee_current_jumps_higher() {
    for variant in [Variant::Default, Variant::AsPrinted] {
        check_monotone("knee current (A)", &[6.0, 9.0, 12.0], 1.0, |current| {
            let genome = Genome {
                i_k: Some(vec![current]),
                ..crouch(0.13)
            };
            Leg::new(&genome, variant).unwrap().simulate()
        });
    }
}

// ---------------------------------------------------------------------------------------------
// The general (x_f ≠ 0) simulation path.

/// Simulates `genome` with a recorder; every output and every sample must be finite. With
/// `min_height` the stance must be a real jump: a liftoff at least that high.
fn check_offset_foot(genome: Genome, min_height: Option<f64>) {
    for variant in [Variant::Default, Variant::AsPrinted] {
        let leg = Leg::new(&genome, variant).unwrap();
        let mut trajectory = Trajectory::every(1);
        let jump = leg.simulate_with(&mut trajectory);
        let label = format!("x_f0 = {}, rho = {}, {variant:?}", genome.x_f0, genome.rho);
        let (_, bits) = jump_bits(&jump);
        assert!(
            bits.iter().all(|&b| f64::from_bits(b).is_finite()),
            "{label}: {jump:?}"
        );
        assert!(jump.height_m >= 0.0, "{label}: {jump:?}");
        assert!(!trajectory.samples.is_empty(), "{label}");
        for s in &trajectory.samples {
            let values = [
                s.t, s.y, s.y_dot, s.theta_t, s.theta_s, s.theta_k, s.theta_h, s.tau_t, s.tau_s,
                s.f_x, s.f_y, s.i_h_cmd, s.i_h, s.i_k_cmd, s.i_k,
            ];
            assert!(values.iter().all(|v| v.is_finite()), "{label}: {s:?}");
        }
        if let Some(min_height) = min_height {
            assert_eq!(jump.end_reason, EndReason::Liftoff, "{label}: {jump:?}");
            assert!(jump.height_m > min_height, "{label}: {jump:?}");
        }
    }
}

#[test]
fn an_offset_foot_simulates_and_stays_finite() {
    for x_f0 in [-0.05, -0.01, 0.01, 0.05] {
        check_offset_foot(
            Genome {
                x_f0,
                ..crouch(0.13)
            },
            Some(0.5),
        );
        // At x_f0 = −0.05 the catapult's flexing hip current lifts the foot at the first step.
        check_offset_foot(Genome { x_f0, ..catapult() }, None);
        let sea = Genome {
            x_f0,
            rho: 1,
            n_h: 77.62,
            n_k: 77.51,
            k_t: 54.54,
            k_s: 54.74,
            ..Genome::prototype(0.12)
        };
        check_offset_foot(sea, Some(1.0));
    }
}

#[test]
fn a_tiny_foot_offset_jumps_like_the_centred_foot() {
    for genome in [crouch(0.119), catapult()] {
        let centred = simulate(&genome, Variant::Default).unwrap();
        let offset = simulate(
            &Genome {
                x_f0: 1e-9,
                ..genome
            },
            Variant::Default,
        )
        .unwrap();
        assert_eq!(offset.end_reason, centred.end_reason);
        assert_close("height", offset.height_m, centred.height_m, 1e-6, 0.0);
        assert_close("energy", offset.energy_j, centred.energy_j, 1e-6, 0.0);
    }
}

// ---------------------------------------------------------------------------------------------
// Genome validation: every invalid genome is an error naming its field.

/// The catapult genome (one step per motor) with `edit` applied: the base of every case.
fn edited(edit: impl FnOnce(&mut Genome)) -> Genome {
    let mut genome = catapult();
    edit(&mut genome);
    genome
}

/// The edited genome must be rejected, under both variants, with an error on `field`.
fn check_rejected(edit: impl FnOnce(&mut Genome), field: &str) {
    let genome = edited(edit);
    for variant in [Variant::Default, Variant::AsPrinted] {
        match Leg::new(&genome, variant) {
            Ok(_) => panic!("{genome:?} was accepted, expected an error on {field}"),
            Err(error) => {
                assert_eq!(error.field, field, "{genome:?}: {error}");
                assert!(error.to_string().starts_with(field), "{error}");
            }
        }
    }
}

/// The edited genome must be accepted and simulate.
fn check_accepted(edit: impl FnOnce(&mut Genome)) {
    let genome = edited(edit);
    let jump = simulate(&genome, Variant::Default)
        .unwrap_or_else(|error| panic!("{genome:?} was rejected: {error}"));
    assert!(jump.height_m.is_finite());
}

#[test]
fn initial_heights_outside_the_kinematic_range_are_rejected_on_y_b0() {
    check_rejected(|g| g.y_b0 = 0.0, "y_b0");
    check_rejected(|g| g.y_b0 = -0.1, "y_b0");
    check_rejected(|g| g.y_b0 = 0.3, "y_b0");
    check_rejected(|g| g.y_b0 = 2.0 * L, "y_b0");
    check_rejected(|g| g.y_b0 = 2.0 * L * C_EXTENDED, "y_b0");
    check_rejected(|g| g.y_b0 = 2.0 * L * C_COLLAPSE, "y_b0");
    check_rejected(|g| g.y_b0 = f64::NAN, "y_b0");
    check_rejected(|g| g.y_b0 = f64::INFINITY, "y_b0");
    // A foot too far to the side leaves the leg too short for this height.
    check_rejected(|g| (g.x_f0, g.y_b0) = (0.2, 0.2), "y_b0");
}

#[test]
fn mismatched_profile_lengths_are_rejected_on_the_current_field() {
    check_rejected(|g| (g.i_h, g.t_h) = (Some(vec![-1.0, -7.5]), vec![]), "i_h");
    check_rejected(|g| (g.i_h, g.t_h) = (Some(vec![-7.5]), vec![0.1]), "i_h");
    check_rejected(|g| (g.i_h, g.t_h) = (Some(vec![]), vec![]), "i_h");
    check_rejected(|g| (g.i_h, g.t_h) = (None, vec![0.1]), "i_h");
    check_rejected(|g| (g.i_k, g.t_k) = (Some(vec![1.0, 12.0]), vec![]), "i_k");
    check_rejected(
        |g| (g.i_k, g.t_k) = (Some(vec![12.0]), vec![0.1, 0.2]),
        "i_k",
    );
}

#[test]
fn non_finite_currents_are_rejected_with_their_index() {
    check_rejected(|g| g.i_h = Some(vec![f64::NAN, -7.5]), "i_h[0]");
    check_rejected(|g| g.i_k = Some(vec![9.0, f64::INFINITY]), "i_k[1]");
}

#[test]
fn time_stamps_outside_the_stance_window_are_rejected_with_their_index() {
    check_rejected(|g| g.t_h = vec![-0.1], "t_h[0]");
    check_rejected(|g| g.t_h = vec![1.6], "t_h[0]");
    check_rejected(|g| g.t_h = vec![T_MAX + 1e-12], "t_h[0]");
    check_rejected(|g| g.t_h = vec![f64::NAN], "t_h[0]");
    check_rejected(|g| g.t_k = vec![-1e-12], "t_k[0]");
    check_rejected(|g| g.t_k = vec![f64::NAN], "t_k[0]");
    check_rejected(
        |g| (g.i_k, g.t_k) = (Some(vec![1.0, 2.0, 3.0]), vec![0.1, f64::INFINITY]),
        "t_k[1]",
    );
}

#[test]
fn actuator_parameters_out_of_range_are_rejected_on_their_field() {
    check_rejected(|g| (g.rho, g.k_t) = (1, 0.0), "K_t");
    check_rejected(|g| (g.rho, g.k_t) = (1, -5.0), "K_t");
    check_rejected(|g| (g.rho, g.k_t) = (0, -5.0), "K_t");
    check_rejected(|g| g.k_t = f64::NAN, "K_t");
    check_rejected(|g| g.rho = 2, "rho");
    check_rejected(|g| g.rho = 255, "rho");
    for bad in [0.0, -0.0, -1.0, f64::NAN, f64::INFINITY] {
        check_rejected(|g| g.n_h = bad, "n_h");
        check_rejected(|g| g.n_k = bad, "n_k");
        check_rejected(|g| g.k_s = bad, "K_s");
    }
}

#[test]
fn non_finite_foot_offsets_are_rejected_on_x_f0() {
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        check_rejected(|g| g.x_f0 = bad, "x_f0");
    }
}

#[test]
fn time_stamps_at_the_ends_of_the_stance_window_are_accepted() {
    check_accepted(|g| g.t_h = vec![0.0]);
    check_accepted(|g| g.t_h = vec![T_MAX]);
    check_accepted(|g| (g.i_k, g.t_k) = (Some(vec![1.0, 12.0, 6.0]), vec![0.0, T_MAX]));
    check_accepted(|g| (g.i_k, g.t_k) = (Some(vec![1.0, 12.0, 6.0]), vec![T_MAX, 0.0]));
    check_accepted(|g| (g.rho, g.k_t) = (1, 1e-3));
}

/// A hip profile (currents, stamps) on the catapult genome.
fn hip(currents: &[f64], stamps: &[f64]) -> Genome {
    edited(|g| (g.i_h, g.t_h) = (Some(currents.to_vec()), stamps.to_vec()))
}

/// A knee profile (currents, stamps) on the catapult genome.
fn knee(currents: &[f64], stamps: &[f64]) -> Genome {
    edited(|g| (g.i_k, g.t_k) = (Some(currents.to_vec()), stamps.to_vec()))
}

/// The unsorted genome must simulate bit for bit like the sorted one, under both variants.
fn check_sorted_like(unsorted: Genome, sorted: Genome) {
    for variant in [Variant::Default, Variant::AsPrinted] {
        let a = simulate(&unsorted, variant).unwrap();
        let b = simulate(&sorted, variant).unwrap();
        assert_eq!(jump_bits(&a), jump_bits(&b), "{unsorted:?} vs {sorted:?}");
    }
}

#[test]
fn unsorted_time_stamps_are_sorted_together_with_their_currents() {
    check_sorted_like(
        hip(&[1.47, -3.0, -7.5], &[0.2, 0.099]),
        hip(&[1.47, -7.5, -3.0], &[0.099, 0.2]),
    );
    check_sorted_like(
        knee(&[9.77, 4.0, 12.0, 6.0], &[0.15, 0.103, 0.05]),
        knee(&[9.77, 6.0, 12.0, 4.0], &[0.05, 0.103, 0.15]),
    );
    // Ties keep their order (a stable sort), so the later of two equal stamps wins.
    check_sorted_like(
        hip(&[1.47, -2.0, -5.0, -7.5], &[0.15, 0.1, 0.1]),
        hip(&[1.47, -7.5, -2.0], &[0.1, 0.15]),
    );
}

#[test]
fn the_order_of_the_steps_matters() {
    // Otherwise the sorting test above could pass with a model that ignores the stamps.
    let a = simulate(&hip(&[1.47, -3.0, -7.5], &[0.099, 0.2]), Variant::Default).unwrap();
    let b = simulate(&hip(&[1.47, -7.5, -3.0], &[0.099, 0.2]), Variant::Default).unwrap();
    assert_ne!(jump_bits(&a), jump_bits(&b));
}

#[test]
fn an_sea_too_stiff_for_the_euler_step_is_rejected_naming_the_spring() {
    use evojump::model::{Genome, Leg, Variant};
    let knee = Genome {
        n_k: 0.1224,
        k_s: 472_310.0,
        ..Genome::prototype(0.2)
    };
    let error = Leg::new(&knee, Variant::Default).expect_err("unstable knee SEA accepted");
    assert_eq!(error.field, "K_s", "{error}");
    let hip = Genome {
        rho: 1,
        n_h: 0.5,
        k_t: 400.0,
        ..Genome::prototype(0.2)
    };
    let error = Leg::new(&hip, Variant::Default).expect_err("unstable hip SEA accepted");
    assert_eq!(error.field, "K_t", "{error}");
    let huge = Genome {
        n_h: 1e300,
        ..Genome::prototype(0.2)
    };
    let error = Leg::new(&huge, Variant::Default).expect_err("n_h = 1e300 accepted");
    assert_eq!(error.field, "n_h", "{error}");
    // Table V's stiffest, lowest-geared corner stays simulable.
    let corner = Genome {
        rho: 1,
        n_h: 5.0,
        n_k: 5.0,
        k_t: 500.0,
        k_s: 500.0,
        ..Genome::prototype(0.2)
    };
    assert!(Leg::new(&corner, Variant::Default).is_ok());
}
