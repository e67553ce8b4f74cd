//! A validated [`Leg`] and how it is simulated (`docs/model.md`, "One jump"): alone
//! ([`Leg::simulate`]) or in batches on the widest vector lanes the CPU has
//! ([`simulate_batch`]), each leg's kind mapped onto the kernel's monomorphised instances.

use std::borrow::Borrow;

use super::error::GenomeError;
use super::genome::{Checked, Genome, Profile, Variant};
use super::jump::{Jump, Recorder};
use super::kernel::{self, Consts, Drive, Prepared, State};
use super::kinematics::{self, Invalid};
use super::params::G;
use super::robot::Robot;

/// `f::<pre…, LINKS, SEA, PRINTED, post…>(args)` for a kind index of [`Leg::kind`]: the
/// one place that maps a leg's kind onto the kernel's monomorphised instances. `pre` holds
/// types and the `ENERGY` constant, each one token tree.
macro_rules! by_kind {
    ($kind:expr, $($f:ident)::+, [$($pre:tt),*], [$($post:ty),*], ($($arg:expr),*)) => {
        match $kind {
            0 => $($f)::+::<$($pre,)* 0, false, false $(, $post)*>($($arg),*),
            1 => $($f)::+::<$($pre,)* 1, false, false $(, $post)*>($($arg),*),
            2 => $($f)::+::<$($pre,)* 2, false, false $(, $post)*>($($arg),*),
            3 => $($f)::+::<$($pre,)* 0, true, false $(, $post)*>($($arg),*),
            4 => $($f)::+::<$($pre,)* 1, true, false $(, $post)*>($($arg),*),
            5 => $($f)::+::<$($pre,)* 2, true, false $(, $post)*>($($arg),*),
            6 => $($f)::+::<$($pre,)* 0, false, true $(, $post)*>($($arg),*),
            7 => $($f)::+::<$($pre,)* 1, false, true $(, $post)*>($($arg),*),
            8 => $($f)::+::<$($pre,)* 2, false, true $(, $post)*>($($arg),*),
            9 => $($f)::+::<$($pre,)* 0, true, true $(, $post)*>($($arg),*),
            10 => $($f)::+::<$($pre,)* 1, true, true $(, $post)*>($($arg),*),
            _ => $($f)::+::<$($pre,)* 2, true, true $(, $post)*>($($arg),*),
        }
    };
}

/// A validated leg with its initial state: ready to simulate, cannot fail.
#[derive(Debug, Clone)]
pub struct Leg {
    variant: Variant,
    rho: u8,
    /// All the kernel reads of the leg: its constants, drives, profiles and initial state.
    pub(super) prepared: Prepared,
}

impl Leg {
    /// Validate `genome` — on its own robot (`genome.robot`, the prototype when absent) —
    /// and compute its static initial stance.
    pub fn new(genome: &Genome, variant: Variant) -> Result<Leg, GenomeError> {
        Leg::with_robot(genome, variant, &genome.robot()?)
    }

    /// [`Leg::new`] on a robot validated before (a job's): the genome's own `robot` field is
    /// not consulted (the GA's decoded genomes have none).
    pub fn with_robot(
        genome: &Genome,
        variant: Variant,
        robot: &Robot,
    ) -> Result<Leg, GenomeError> {
        // Every rule on one field first, then the rules across fields (`Scope::Leg`): a
        // request that breaks both is malformed, not a leg the model rules out.
        let checked: Checked = genome.check_scalars(robot)?;
        Profile::check_fields("h", genome.i_h.as_deref(), &genome.t_h)?;
        Profile::check_fields("k", genome.i_k.as_deref(), &genome.t_k)?;
        checked.check_springs(robot)?;
        let knee_motor = robot.knee_motor;
        let hip_profile = Profile::parse(
            "h",
            genome.i_h.as_deref(),
            &genome.t_h,
            -checked.hip.i_max,
            checked.hip.i_max,
            robot.t_max,
        )?;
        let knee_profile = Profile::parse(
            "k",
            genome.i_k.as_deref(),
            &genome.t_k,
            knee_motor.i_max,
            knee_motor.i_max,
            robot.t_max,
        )?;
        let (l_t, l_s) = (robot.l_t, robot.l_s);
        let pose =
            kinematics::pose_of(l_t, l_s, checked.x_f0, checked.y_b0).map_err(|invalid| {
                let d = checked.x_f0.hypot(checked.y_b0);
                let what = match invalid {
                    Invalid::Extended => "the leg would start fully extended",
                    Invalid::Collapsed => "the leg would start collapsed",
                };
                GenomeError::across(
                    "y_b0",
                    format!(
                        "{what}: need y_b0 > 0 and |l_t − l_s| + 10⁻³·(l_t + l_s) < \
                     √(x_f0² + y_b0²) < (1 − 10⁻⁴)·(l_t + l_s) (l_t + l_s = {:.4} m), got \
                     y_b0 = {}, x_f0 = {} (distance hip–foot {d:.6} m)",
                        l_t + l_s,
                        checked.y_b0,
                        checked.x_f0,
                    ),
                )
            })?;
        // Static stance with a purely vertical ground force F = (0, m_b·g): τ = Jᵀ·F with
        // J = ∂(hip − foot)/∂(θ_t, θ_s), i.e. τ_t0 = −l_t·m_b·g·sin θ_t and
        // τ_s0 = −l_s·m_b·g·sin θ_s (then α·τ_t0 + β·τ_s0 = m_b·g and f_x = 0).
        let weight = robot.m_b * G;
        let tau_t0 = -l_t * weight * pose.theta_t.sin();
        let tau_s0 = -l_s * weight * pose.theta_s.sin();
        let theta_k0 = pose.theta_s + tau_s0 / checked.k_s;
        let theta_h0 = if checked.rho == 1 {
            pose.theta_t + tau_t0 / checked.k_t
        } else {
            pose.theta_t
        };
        let hip = Drive::new(checked.hip, checked.n_h, robot.v_max);
        let prepared = Prepared {
            consts: Consts::new(checked.x_f0, checked.k_s, checked.k_t, robot, &hip),
            initial: State::initial(
                checked.y_b0,
                theta_k0,
                theta_h0,
                &hip_profile,
                &knee_profile,
            ),
            hip,
            knee: Drive::new(knee_motor, checked.n_k, robot.v_max),
            hip_profile,
            knee_profile,
        };
        Ok(Leg {
            variant,
            rho: checked.rho,
            prepared,
        })
    }

    /// Simulate the stance without recording: the GA's hot path.
    pub fn simulate(&self) -> Jump {
        self.simulate_with(&mut ())
    }

    /// Simulate the stance, handing each step to `recorder`.
    pub fn simulate_with<R: Recorder>(&self, recorder: &mut R) -> Jump {
        let mut out = [Jump::UNSET];
        let legs = [&self.prepared];
        // Monomorphise the structural choices so the step loop has no branch on them.
        by_kind!(
            self.kind(),
            kernel::run,
            [f64, true],
            [R],
            (&legs, &mut out, recorder)
        );
        out[0]
    }

    /// What the kernel is monomorphised over, as an index: [`kernel::links`] of the leg's
    /// links and foot (0 any, 1 equal links, 2 equal links with the foot centred), + 3 for a
    /// hip SEA, + 6 for variant `as_printed` (see [`by_kind!`]).
    pub(super) fn kind(&self) -> usize {
        let consts = &self.prepared.consts;
        usize::from(kernel::links(consts.x_f0, consts.l_t, consts.l_s))
            + 3 * usize::from(self.rho == 1)
            + 6 * usize::from(self.variant == Variant::AsPrinted)
    }
}

/// How [`simulate_batch_with`] may use the CPU's vector units. Every choice gives the same
/// bits; they differ only in speed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Lanes {
    /// The widest the CPU has: eight jumps in lock-step on AVX-512, four on AVX2, else one.
    #[default]
    Auto,
    /// At most four lanes (AVX2), one jump at a time without it.
    Four,
    /// One jump at a time.
    Scalar,
}

/// A lane width the CPU supports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Width {
    One,
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    Four,
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    Eight,
}

/// The process-wide cap on [`Lanes::Auto`] ([`set_lanes`]): 0 Auto, 1 Four, 2 Scalar.
static LANES_CAP: std::sync::atomic::AtomicU8 = std::sync::atomic::AtomicU8::new(0);

/// Cap the lane width every batch of this process may use ([`simulate_batch`] and the
/// searches' evaluators, which ask for [`Lanes::Auto`]): `Four` keeps an AVX-512 machine to
/// AVX2's width, to measure or reproduce what an AVX2 machine does. The bits are the same
/// at every width; only the speed differs. `evojump --lanes` / `EVOJUMP_LANES` set it.
pub fn set_lanes(cap: Lanes) {
    let code = match cap {
        Lanes::Auto => 0,
        Lanes::Four => 1,
        Lanes::Scalar => 2,
    };
    LANES_CAP.store(code, std::sync::atomic::Ordering::Relaxed);
}

impl Lanes {
    /// The narrower of `self` and the process-wide cap.
    fn capped(self) -> Lanes {
        match (LANES_CAP.load(std::sync::atomic::Ordering::Relaxed), self) {
            (2, _) | (_, Lanes::Scalar) => Lanes::Scalar,
            (1, _) | (_, Lanes::Four) => Lanes::Four,
            _ => Lanes::Auto,
        }
    }

    fn width(self) -> Width {
        #[cfg(target_arch = "x86_64")]
        {
            let avx512 = || std::arch::is_x86_feature_detected!("avx512f");
            let avx2 = || std::arch::is_x86_feature_detected!("avx2");
            match self.capped() {
                Lanes::Auto if avx512() => Width::Eight,
                Lanes::Auto | Lanes::Four if avx2() => Width::Four,
                _ => Width::One,
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            Width::One
        }
    }
}

/// Simulate many legs, results in order: [`Leg::simulate`] of each, the same bits, faster —
/// legs of one kind run several at a time in vector lanes where the CPU has them.
pub fn simulate_batch(legs: &[impl Borrow<Leg>]) -> Vec<Jump> {
    batch(legs, Lanes::Auto, true)
}

/// [`simulate_batch`] with a choice of lane width (for tests and benchmarks).
pub fn simulate_batch_with(legs: &[impl Borrow<Leg>], lanes: Lanes) -> Vec<Jump> {
    batch(legs, lanes, true)
}

/// [`simulate_batch`] without the electrical totals — `energy_elec_j`, `energy_copper_j` and
/// `power_peak_w` are NaN — for a search whose objective needs none of them: the kernel
/// then skips the work of accumulating them. Every other field is the same bits
/// as [`simulate_batch`]'s.
pub fn simulate_batch_mechanical(legs: &[impl Borrow<Leg>]) -> Vec<Jump> {
    batch(legs, Lanes::Auto, false)
}

/// [`simulate_batch_mechanical`] with a choice of lane width (for tests and benchmarks).
pub fn simulate_batch_mechanical_with(legs: &[impl Borrow<Leg>], lanes: Lanes) -> Vec<Jump> {
    batch(legs, lanes, false)
}

fn batch(legs: &[impl Borrow<Leg>], lanes: Lanes, energy: bool) -> Vec<Jump> {
    let mut out = vec![Jump::UNSET; legs.len()];
    let width = if legs.len() > 1 {
        lanes.width()
    } else {
        Width::One
    };
    if width == Width::One {
        for (leg, out) in legs.iter().zip(&mut out) {
            let leg = leg.borrow();
            *out = scalar(leg.kind(), &leg.prepared, energy);
        }
        return out;
    }
    // Group by kind; each group runs through its own monomorphised kernel.
    let mut groups: [Vec<usize>; 12] = Default::default();
    for (index, leg) in legs.iter().enumerate() {
        groups[leg.borrow().kind()].push(index);
    }
    for (kind, indices) in groups.iter().enumerate().filter(|(_, g)| !g.is_empty()) {
        let group: Vec<&Prepared> = indices
            .iter()
            .map(|&i| &legs[i].borrow().prepared)
            .collect();
        let mut jumps = vec![Jump::UNSET; group.len()];
        run_vector(kind, width, energy, &group, &mut jumps);
        for (&index, jump) in indices.iter().zip(jumps) {
            out[index] = jump;
        }
    }
    out
}

/// One leg of kind `kind` ([`Leg::kind`]) on the scalar kernel, with or without the
/// electrical totals.
fn scalar(kind: usize, leg: &Prepared, energy: bool) -> Jump {
    let mut out = [Jump::UNSET];
    let legs = [leg];
    if energy {
        by_kind!(
            kind,
            kernel::run,
            [f64, true],
            [()],
            (&legs, &mut out, &mut ())
        );
    } else {
        by_kind!(
            kind,
            kernel::run,
            [f64, false],
            [()],
            (&legs, &mut out, &mut ())
        );
    }
    out[0]
}

/// The vector kernel of kind `kind` ([`Leg::kind`]) at a width
/// that [`Lanes::width`] found the CPU to support.
#[cfg(target_arch = "x86_64")]
fn run_vector(kind: usize, width: Width, energy: bool, legs: &[&Prepared], out: &mut [Jump]) {
    use kernel::{run_avx2, run_avx512};
    // SAFETY: `width` comes from `Lanes::width`, which checked the CPU's features.
    unsafe {
        match (width, energy) {
            (Width::Eight, true) => by_kind!(kind, run_avx512, [true], [], (legs, out)),
            (Width::Eight, false) => by_kind!(kind, run_avx512, [false], [], (legs, out)),
            (Width::Four, true) => by_kind!(kind, run_avx2, [true], [], (legs, out)),
            (Width::Four, false) => by_kind!(kind, run_avx2, [false], [], (legs, out)),
            (Width::One, _) => {
                unreachable!("the scalar width never reaches the vector kernels")
            }
        }
    }
}

#[cfg(not(target_arch = "x86_64"))]
fn run_vector(kind: usize, _: Width, energy: bool, legs: &[&Prepared], out: &mut [Jump]) {
    for (leg, out) in legs.iter().zip(out) {
        *out = scalar(kind, leg, energy);
    }
}
