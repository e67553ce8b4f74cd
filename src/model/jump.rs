//! What a simulation hands back: a [`Jump`] (how the stance ended, its height, penalty
//! clocks and energies) and, for plots, the [`Sample`]s a [`Recorder`] keeps. The kernel
//! writes these and the rest of the model reads them; they depend on nothing else.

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
    /// Electrical energy drawn by both motors, no regeneration: Σ Δt·Σ_m max(P_m, 0), J.
    pub energy_elec_j: f64,
    /// Copper loss Σ Δt·Σ_m R_m·i_m², J.
    pub energy_copper_j: f64,
    /// Peak electrical power max_k Σ_m max(P_m, 0), W.
    pub power_peak_w: f64,
    /// The robot's integration step Δt, s (the shortest stance).
    pub dt_s: f64,
    /// The robot's fully extended leg l_t + l_s, m.
    pub leg_length_m: f64,
}

impl Jump {
    /// A placeholder the kernel overwrites.
    pub(super) const UNSET: Jump = Jump {
        end_reason: EndReason::Timeout,
        height_m: 0.0,
        end_time_s: 0.0,
        end_height_m: 0.0,
        end_velocity_mps: 0.0,
        y_min_m: 0.0,
        slip_time_s: 0.0,
        knee_stop_time_s: 0.0,
        thigh_max_time_s: 0.0,
        shank_min_time_s: 0.0,
        energy_j: 0.0,
        energy_elec_j: 0.0,
        energy_copper_j: 0.0,
        power_peak_w: 0.0,
        dt_s: 0.0,
        leg_length_m: 0.0,
    };

    /// Stance time T = max(t_end, Δt), s.
    pub fn stance_time_s(&self) -> f64 {
        self.end_time_s.max(self.dt_s)
    }

    /// Height of the foot above the ground at the top of flight, m.
    pub fn foot_clearance_m(&self) -> f64 {
        self.height_m - self.leg_length_m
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
