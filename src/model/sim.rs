//! One simulated jump (`model-spec.md` §4–7): a validated [`Leg`] and its Euler time loop.

use super::genome::{Checked, Genome, GenomeError, Profile, Variant};
use super::kinematics::{self, Invalid, Pose};
use super::params::{DT, G, L, MU, Motor, PSI_MIN, Plant, STEPS, THETA_MAX, THETA_MIN, V_MAX};

/// How a simulated stance ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum EndReason {
    /// f_y ≤ 0: the foot left the ground. The only valid jump.
    Liftoff,
    /// The leg reached full extension before liftoff: height computed, fitness 0.
    Extension,
    /// The leg folded up (or the state became non-finite): height 0, fitness 0.
    Collapse,
    /// No liftoff by t_max: height 0, fitness 0.
    Timeout,
}

impl EndReason {
    /// The name used in JSON.
    pub fn as_str(self) -> &'static str {
        match self {
            EndReason::Liftoff => "liftoff",
            EndReason::Extension => "extension",
            EndReason::Collapse => "collapse",
            EndReason::Timeout => "timeout",
        }
    }
}

/// The penalty factors f1..f4 of Eq. 12, each in [0, 1].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Penalties {
    /// f1: foot slip.
    pub slip: f64,
    /// f2: knee hard stop.
    pub knee_stop: f64,
    /// f3: thigh beyond θ_max.
    pub thigh_max: f64,
    /// f4: shank beyond θ_min.
    pub shank_min: f64,
}

/// The outcome of one simulated stance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jump {
    /// How the stance ended.
    pub end_reason: EndReason,
    /// Body height at the top of flight, m (0 for collapse and timeout).
    pub height_m: f64,
    /// Time of the last simulated state, s (the liftoff time for a liftoff).
    pub end_time_s: f64,
    /// Hip height at the last simulated state, m.
    pub end_height_m: f64,
    /// Vertical hip velocity at the last simulated state, m/s.
    pub end_velocity_mps: f64,
    /// Lowest hip height during stance, m.
    pub y_min_m: f64,
    /// Time the foot force lay outside the friction cone, s.
    pub slip_time_s: f64,
    /// Time the knee spent past its hard stop, s.
    pub knee_stop_time_s: f64,
    /// Time the thigh spent above θ_max, s.
    pub thigh_max_time_s: f64,
    /// Time the shank spent below θ_min, s.
    pub shank_min_time_s: f64,
    /// Work done by both joints on the leg, J.
    pub energy_j: f64,
}

impl Jump {
    /// Stance time T = max(t_end, Δt), s.
    pub fn stance_time_s(&self) -> f64 {
        self.end_time_s.max(DT)
    }

    /// Height of the foot above the ground at the top of flight, m.
    pub fn foot_clearance_m(&self) -> f64 {
        self.height_m - 2.0 * L
    }

    /// Fraction of the stance spent slipping.
    pub fn slip_fraction(&self) -> f64 {
        self.slip_time_s / self.stance_time_s()
    }

    /// Eq. 12: f_i = max(0, 1 − T_i/T).
    pub fn penalties(&self) -> Penalties {
        let stance = self.stance_time_s();
        let factor = |time: f64| (1.0 - time / stance).max(0.0);
        Penalties {
            slip: factor(self.slip_time_s),
            knee_stop: factor(self.knee_stop_time_s),
            thigh_max: factor(self.thigh_max_time_s),
            shank_min: factor(self.shank_min_time_s),
        }
    }

    /// Eq. 11: F = h·f2·f3·f4 (·f1 when slip is enforced); 0 unless the leg lifted off.
    pub fn fitness(&self, enforce_slip: bool) -> f64 {
        if self.end_reason != EndReason::Liftoff {
            return 0.0;
        }
        let p = self.penalties();
        let f = self.height_m * p.knee_stop * p.thigh_max * p.shank_min;
        if enforce_slip { f * p.slip } else { f }
    }
}

/// One recorded instant of a jump, for plots.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Sample {
    /// Time, s.
    pub t: f64,
    /// Hip height, m.
    pub y: f64,
    /// Hip vertical velocity, m/s.
    pub y_dot: f64,
    /// Thigh angle, rad.
    pub theta_t: f64,
    /// Shank angle, rad.
    pub theta_s: f64,
    /// Knee spring rest angle (joint side), rad.
    pub theta_k: f64,
    /// Hip spring rest angle (joint side), rad; θ_t for the rigid hip.
    pub theta_h: f64,
    /// Thigh (hip joint) torque, N·m.
    pub tau_t: f64,
    /// Shank (knee joint) torque, N·m.
    pub tau_s: f64,
    /// Horizontal ground force, N.
    pub f_x: f64,
    /// Vertical ground force, N.
    pub f_y: f64,
    /// Commanded hip current, A.
    pub i_h_cmd: f64,
    /// Realised hip armature current, A.
    pub i_h: f64,
    /// Commanded knee current, A.
    pub i_k_cmd: f64,
    /// Realised knee armature current, A.
    pub i_k: f64,
}

/// Receives samples during a simulation. The no-op `()` compiles away in the GA's hot path.
pub trait Recorder {
    /// Called once per step after the forces are known; `last` marks the liftoff step.
    /// `sample` is only evaluated by recorders that keep it.
    fn record(&mut self, step: u32, last: bool, sample: impl FnOnce() -> Sample);
}

impl Recorder for () {
    #[inline(always)]
    fn record(&mut self, _: u32, _: bool, _: impl FnOnce() -> Sample) {}
}

/// Keeps every `stride`-th sample and the liftoff sample.
#[derive(Debug, Clone)]
pub struct Trajectory {
    /// Steps between kept samples (≥ 1).
    pub stride: u32,
    /// The kept samples, in time order.
    pub samples: Vec<Sample>,
}

impl Trajectory {
    /// A recorder keeping every `stride`-th step (0 is read as 1).
    pub fn every(stride: u32) -> Trajectory {
        Trajectory {
            stride: stride.max(1),
            samples: Vec::new(),
        }
    }
}

impl Recorder for Trajectory {
    fn record(&mut self, step: u32, last: bool, sample: impl FnOnce() -> Sample) {
        if last || step.is_multiple_of(self.stride) {
            self.samples.push(sample());
        }
    }
}

/// A motor with its gear ratio, with the constants of its inner loop hoisted.
#[derive(Debug, Clone, Copy)]
struct Drive {
    motor: Motor,
    ratio: f64,
    /// V_max/R, A.
    v_over_r: f64,
    /// K/R, A·s/rad.
    k_over_r: f64,
    /// 1/(J·n), for dω/dt.
    inv_j_n: f64,
    /// 1/(η_f·n) and 1/(η_b·n): the joint torque reflected to the motor, without a
    /// division in the step loop.
    inv_eta_n: [f64; 2],
}

impl Drive {
    fn new(motor: Motor, ratio: f64) -> Drive {
        Drive {
            motor,
            ratio,
            v_over_r: V_MAX / motor.resistance,
            k_over_r: motor.torque_constant / motor.resistance,
            inv_j_n: 1.0 / (motor.inertia * ratio),
            inv_eta_n: [
                1.0 / (motor.eta_forward * ratio),
                1.0 / (motor.eta_back * ratio),
            ],
        }
    }

    /// Variant `default`: the sign-symmetric voltage limit and the efficiency of the effective
    /// motor torque τ̄ (§5). Returns (realised current, whether the gearbox drives forward).
    /// Written without `clamp` so that a non-finite speed cannot panic.
    #[inline(always)]
    fn symmetric(&self, i_cmd: f64, speed: f64) -> (f64, bool) {
        let back_emf = self.k_over_r * speed;
        let upper = self.v_over_r - back_emf;
        let lower = -self.v_over_r - back_emf;
        let (current, torque_sign) = if i_cmd > upper {
            (upper, 1.0)
        } else if i_cmd < lower {
            (lower, -1.0)
        } else {
            (i_cmd, sign(i_cmd))
        };
        (current, speed * torque_sign >= 0.0)
    }

    /// Variant `as_printed`: Eq. 1/3/4 literally — the current is limited only above +θ̇*.
    #[inline(always)]
    fn printed_limit(&self, i_cmd: f64, speed: f64) -> f64 {
        let upper = self.v_over_r - self.k_over_r * speed;
        if i_cmd <= upper { i_cmd } else { upper }
    }

    /// η = η_f when driving forward, else the back-driven 2/η_f.
    #[inline(always)]
    fn efficiency(&self, forward: bool) -> f64 {
        if forward {
            self.motor.eta_forward
        } else {
            self.motor.eta_back
        }
    }

    /// dω/dt of an SEA's joint-side rest angle (Eq. 2 divided by n).
    #[inline(always)]
    fn sea_acceleration(&self, current: f64, speed: f64, tau: f64, forward: bool) -> f64 {
        let reflected = tau * self.inv_eta_n[usize::from(!forward)];
        (self.motor.torque_constant * current - self.motor.damping * speed - reflected)
            * self.inv_j_n
    }
}

#[inline(always)]
fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// A validated leg with its initial state: ready to simulate, cannot fail.
#[derive(Debug, Clone)]
pub struct Leg {
    variant: Variant,
    body_mass: f64,
    x_f0: f64,
    y_b0: f64,
    rho: u8,
    k_t: f64,
    k_s: f64,
    hip: Drive,
    knee: Drive,
    hip_profile: Profile,
    knee_profile: Profile,
    theta_k0: f64,
    theta_h0: f64,
}

/// The state of §4; θ_h, ω_h are unused for the rigid hip.
#[derive(Debug, Clone, Copy)]
struct State {
    y: f64,
    y_dot: f64,
    theta_k: f64,
    omega_k: f64,
    theta_h: f64,
    omega_h: f64,
}

impl Leg {
    /// Validate `genome` for the prototype leg and compute its static initial stance (§7).
    pub fn new(genome: &Genome, variant: Variant) -> Result<Leg, GenomeError> {
        Leg::with_plant(genome, variant, &Plant::PROTOTYPE)
    }

    /// [`Leg::new`] for another plant (body mass, motors). The plant is trusted: it comes
    /// from code, not from users.
    pub fn with_plant(
        genome: &Genome,
        variant: Variant,
        plant: &Plant,
    ) -> Result<Leg, GenomeError> {
        let checked: Checked = genome.check_scalars(plant)?;
        let knee_motor = plant.knee;
        let hip_profile = Profile::parse(
            "h",
            genome.i_h.as_deref(),
            &genome.t_h,
            -checked.hip.i_max,
            checked.hip.i_max,
        )?;
        let knee_profile = Profile::parse(
            "k",
            genome.i_k.as_deref(),
            &genome.t_k,
            knee_motor.i_max,
            knee_motor.i_max,
        )?;
        let pose = kinematics::pose(checked.x_f0, checked.y_b0).map_err(|invalid| {
            let d = checked.x_f0.hypot(checked.y_b0);
            let what = match invalid {
                Invalid::Extended => "the leg would start fully extended",
                Invalid::Collapsed => "the leg would start collapsed",
            };
            GenomeError::new(
                "y_b0",
                format!(
                    "{what}: need y_b0 > 0 and 10⁻³ < √(x_f0² + y_b0²)/2l < 1 − 10⁻⁴ \
                     (2l = {:.4} m), got y_b0 = {}, x_f0 = {} (c = {:.6})",
                    2.0 * L,
                    checked.y_b0,
                    checked.x_f0,
                    d / (2.0 * L)
                ),
            )
        })?;
        // Static stance with a purely vertical ground force: α·τ_t0 + β·τ_s0 = m_b·g and
        // −sin θ_s·τ_t0 + sin θ_t·τ_s0 = 0. The determinant is α·sin θ_t + β·sin θ_s = −1/l,
        // so τ_t0 = −l·m_b·g·sin θ_t and τ_s0 = −l·m_b·g·sin θ_s (Cramer).
        let weight = plant.body_mass * G;
        let tau_t0 = -L * weight * pose.theta_t.sin();
        let tau_s0 = -L * weight * pose.theta_s.sin();
        let theta_k0 = pose.theta_s + tau_s0 / checked.k_s;
        let theta_h0 = if checked.rho == 1 {
            pose.theta_t + tau_t0 / checked.k_t
        } else {
            pose.theta_t
        };
        Ok(Leg {
            variant,
            body_mass: plant.body_mass,
            x_f0: checked.x_f0,
            y_b0: checked.y_b0,
            rho: checked.rho,
            k_t: checked.k_t,
            k_s: checked.k_s,
            hip: Drive::new(checked.hip, checked.n_h),
            knee: Drive::new(knee_motor, checked.n_k),
            hip_profile,
            knee_profile,
            theta_k0,
            theta_h0,
        })
    }

    /// Simulate the stance without recording: the GA's hot path.
    pub fn simulate(&self) -> Jump {
        self.simulate_with(&mut ())
    }

    /// Simulate the stance, handing each step to `recorder`.
    pub fn simulate_with<R: Recorder>(&self, recorder: &mut R) -> Jump {
        // Monomorphise the two structural choices so the step loop has no branch on them.
        match (self.x_f0 == 0.0, self.rho == 1) {
            (true, false) => self.run::<true, false, R>(recorder),
            (true, true) => self.run::<true, true, R>(recorder),
            (false, false) => self.run::<false, false, R>(recorder),
            (false, true) => self.run::<false, true, R>(recorder),
        }
    }

    #[inline(always)]
    fn pose<const CENTRED: bool>(&self, y: f64) -> Result<Pose, Invalid> {
        if CENTRED {
            kinematics::pose_centred(y)
        } else {
            kinematics::pose(self.x_f0, y)
        }
    }

    fn run<const CENTRED: bool, const SEA: bool, R: Recorder>(&self, recorder: &mut R) -> Jump {
        let printed = self.variant == Variant::AsPrinted;
        let (hip, knee) = (&self.hip, &self.knee);
        let (n_h, n_k) = (hip.ratio, knee.ratio);
        // Rigid-hip constants of Eq. 8–10.
        let j_h = hip.motor.inertia;
        let n2_j = n_h * n_h * j_h;
        let n2_b = n_h * n_h * hip.motor.damping;
        let body_mass = self.body_mass;
        let weight = body_mass * G;
        let k_hip = hip.motor.torque_constant;

        let mut state = State {
            y: self.y_b0,
            y_dot: 0.0,
            theta_k: self.theta_k0,
            omega_k: 0.0,
            theta_h: self.theta_h0,
            omega_h: 0.0,
        };
        let mut hip_step = 0usize;
        let mut knee_step = 0usize;
        let mut y_min = f64::INFINITY;
        let (mut slip, mut stop, mut thigh, mut shank, mut energy) = (0.0, 0.0, 0.0, 0.0, 0.0);

        let finish = |reason: EndReason, t: f64, s: &State, y_min: f64, totals: [f64; 5]| {
            // A runaway (non-finite) state is no jump at all: a collapse, its non-finite
            // numbers reported as 0 so that no output is ever NaN or infinite.
            let runaway = !(s.y.is_finite() && s.y_dot.is_finite() && totals[4].is_finite());
            let finite = |x: f64| if x.is_finite() { x } else { 0.0 };
            let (reason, height) = match reason {
                _ if runaway => (EndReason::Collapse, 0.0),
                EndReason::Liftoff | EndReason::Extension => {
                    let height = s.y + s.y_dot.max(0.0).powi(2) / (2.0 * G);
                    if height.is_finite() {
                        (reason, height)
                    } else {
                        (EndReason::Collapse, 0.0)
                    }
                }
                EndReason::Collapse | EndReason::Timeout => (reason, 0.0),
            };
            let totals = totals.map(finite);
            Jump {
                end_reason: reason,
                height_m: height,
                end_time_s: t,
                end_height_m: finite(s.y),
                end_velocity_mps: finite(s.y_dot),
                y_min_m: finite(y_min),
                slip_time_s: totals[0],
                knee_stop_time_s: totals[1],
                thigh_max_time_s: totals[2],
                shank_min_time_s: totals[3],
                energy_j: totals[4],
            }
        };

        for step in 0..=STEPS {
            let t = f64::from(step) * DT;
            y_min = y_min.min(state.y);
            // 1. Kinematics; an invalid state ends the stance.
            let pose = match self.pose::<CENTRED>(state.y) {
                Ok(pose) => pose,
                Err(invalid) => {
                    let reason = match invalid {
                        Invalid::Extended => EndReason::Extension,
                        Invalid::Collapsed => EndReason::Collapse,
                    };
                    return finish(reason, t, &state, y_min, [slip, stop, thigh, shank, energy]);
                }
            };

            // 2. Commanded currents (steps, `t >= t_j`), torques and accelerations.
            while hip_step < self.hip_profile.times.len() && t >= self.hip_profile.times[hip_step] {
                hip_step += 1;
            }
            while knee_step < self.knee_profile.times.len()
                && t >= self.knee_profile.times[knee_step]
            {
                knee_step += 1;
            }
            let i_h_cmd = self.hip_profile.currents[hip_step];
            let i_k_cmd = self.knee_profile.currents[knee_step];

            // Knee SEA (Eq. 2).
            let tau_s = self.k_s * (state.theta_k - pose.theta_s);
            let w_k = n_k * state.omega_k;
            let (i_k, forward_k) = if printed {
                (knee.printed_limit(i_k_cmd, w_k), w_k * tau_s >= 0.0)
            } else {
                knee.symmetric(i_k_cmd, w_k)
            };
            let omega_k_dot = knee.sea_acceleration(i_k, w_k, tau_s, forward_k);

            let (i_h, tau_t, y_ddot, omega_h_dot, hip_rate) = if SEA {
                let tau_t = self.k_t * (state.theta_h - pose.theta_t);
                let w_h = n_h * state.omega_h;
                let (i_h, forward_h) = if printed {
                    // The hip SEA extends at negative speed: evaluate the printed limit in
                    // its mirrored frame.
                    (-hip.printed_limit(-i_h_cmd, -w_h), w_h * tau_t >= 0.0)
                } else {
                    hip.symmetric(i_h_cmd, w_h)
                };
                let omega_h_dot = hip.sea_acceleration(i_h, w_h, tau_t, forward_h);
                let y_ddot = (pose.alpha * tau_t + pose.beta * tau_s - weight) / body_mass;
                (i_h, tau_t, y_ddot, omega_h_dot, state.omega_h)
            } else {
                let (alpha, alpha_prime) = (pose.alpha, pose.alpha_prime);
                let y_dot = state.y_dot;
                let w_h = n_h * alpha * y_dot;
                // Eq. 8–10 with T_m = K·i and C = −n_h²·J·α'.
                let rigid = |i_h: f64, eta: f64| {
                    let torque = k_hip * i_h;
                    let mass = body_mass + eta * n2_j * alpha * alpha;
                    let coriolis = -n2_j * alpha_prime;
                    // 1/M depends only on the pose and η: computed off the ẏ → ÿ chain.
                    let inv_mass = 1.0 / mass;
                    let y_ddot = (alpha
                        * eta
                        * (n_h * torque + coriolis * y_dot * y_dot - alpha * n2_b * y_dot)
                        + pose.beta * tau_s
                        - weight)
                        * inv_mass;
                    let tau_t = eta
                        * n_h
                        * (torque
                            - j_h * n_h * (alpha * y_ddot + alpha_prime * y_dot * y_dot)
                            - hip.motor.damping * w_h);
                    (y_ddot, tau_t)
                };
                if printed {
                    let i_h = hip.printed_limit(i_h_cmd, w_h);
                    let (mut y_ddot, mut tau_t) = rigid(i_h, hip.motor.eta_forward);
                    if w_h * tau_t < 0.0 {
                        (y_ddot, tau_t) = rigid(i_h, hip.motor.eta_back);
                    }
                    (i_h, tau_t, y_ddot, 0.0, alpha * y_dot)
                } else {
                    let (i_h, forward_h) = hip.symmetric(i_h_cmd, w_h);
                    let (y_ddot, tau_t) = rigid(i_h, hip.efficiency(forward_h));
                    (i_h, tau_t, y_ddot, 0.0, alpha * y_dot)
                }
            };
            let f_y = pose.f_y(tau_t, tau_s);
            let f_x = pose.f_x(tau_t, tau_s);

            // 3. Liftoff.
            let liftoff = step >= 1 && f_y <= 0.0;
            recorder.record(step, liftoff, || Sample {
                t,
                y: state.y,
                y_dot: state.y_dot,
                theta_t: pose.theta_t,
                theta_s: pose.theta_s,
                theta_k: state.theta_k,
                theta_h: if SEA { state.theta_h } else { pose.theta_t },
                tau_t,
                tau_s,
                f_x,
                f_y,
                i_h_cmd,
                i_h,
                i_k_cmd,
                i_k,
            });
            if liftoff {
                return finish(
                    EndReason::Liftoff,
                    t,
                    &state,
                    y_min,
                    [slip, stop, thigh, shank, energy],
                );
            }

            // 4. Penalty clocks and energy over [t, t + Δt).
            if f_x.abs() > MU * f_y {
                slip += DT;
            }
            if pose.psi < PSI_MIN {
                stop += DT;
            }
            if pose.theta_t > THETA_MAX {
                thigh += DT;
            }
            if pose.theta_s < THETA_MIN {
                shank += DT;
            }
            energy += DT * (tau_t * hip_rate + tau_s * state.omega_k);

            // 5. Explicit Euler.
            state.y += DT * state.y_dot;
            state.y_dot += DT * y_ddot;
            state.theta_k += DT * state.omega_k;
            state.omega_k += DT * omega_k_dot;
            if SEA {
                state.theta_h += DT * state.omega_h;
                state.omega_h += DT * omega_h_dot;
            }
        }
        finish(
            EndReason::Timeout,
            f64::from(STEPS) * DT,
            &state,
            y_min,
            [slip, stop, thigh, shank, energy],
        )
    }
}
