//! A motor with its gear ratio as the loop sees it (§5): the voltage limit of each variant,
//! the gearbox's direction and efficiency, and the SEA rotor's acceleration.

use super::layout::lane_struct;
use crate::model::lanes::{self, Real};
use crate::model::robot::Motor;

lane_struct! {
    /// A motor with its gear ratio, with the constants of its loop hoisted.
    Drive {
        /// Gear ratio n.
        ratio,
        /// V_max/R, A.
        v_over_r,
        /// K/R, A·s/rad.
        k_over_r,
        /// Torque constant K, N·m/A.
        torque_constant,
        /// Viscous damping B, N·m·s/rad.
        damping,
        /// Rotor inertia J, kg·m².
        inertia,
        /// Winding resistance R, Ω.
        resistance,
        /// η_f.
        eta_forward,
        /// The η of the back-driven gearbox, 1/η_b.
        eta_back,
        /// 1/(J·n), for dω/dt.
        inv_j_n,
        /// 1/(η_f·n): the joint torque reflected to the motor, forward.
        inv_eta_forward_n,
        /// 1/(η_b·n): the same, back-driven.
        inv_eta_back_n,
        /// The bitwise differences η_f ^ η_b and 1/(η_f·n) ^ 1/(η_b·n), for
        /// [`Real::select_flip`].
        eta_flip, inv_eta_n_flip,
    }
}

impl Drive<f64> {
    pub(crate) fn new(motor: Motor, ratio: f64, v_max: f64) -> Drive<f64> {
        let eta_back = motor.eta_back();
        let inv_eta_forward_n = 1.0 / (motor.eta_forward * ratio);
        let inv_eta_back_n = 1.0 / (eta_back * ratio);
        Drive {
            ratio,
            v_over_r: v_max / motor.resistance,
            k_over_r: motor.torque_constant / motor.resistance,
            torque_constant: motor.torque_constant,
            damping: motor.damping,
            inertia: motor.inertia,
            resistance: motor.resistance,
            eta_forward: motor.eta_forward,
            eta_back,
            inv_j_n: 1.0 / (motor.inertia * ratio),
            inv_eta_forward_n,
            inv_eta_back_n,
            eta_flip: lanes::flip(motor.eta_forward, eta_back),
            inv_eta_n_flip: lanes::flip(inv_eta_forward_n, inv_eta_back_n),
        }
    }
}

impl<V: Real> Drive<V> {
    /// Variant `default`: the sign-symmetric voltage limit and the efficiency of the effective
    /// motor torque τ̄ (§5). Returns (realised current, whether the gearbox drives forward).
    /// `sign` is sign(i_cmd) ([`sign`]), kept beside the command: it changes only when the
    /// command does.
    ///
    /// The current is clamped to [lower, upper] by a minimum and a maximum (one instruction
    /// each, where a blend can be several micro-operations): the same value as "upper above it, lower below it, else
    /// the command" except where a bound is NaN (a runaway state, reported as a collapse) or
    /// a zero of the other sign.
    #[inline(always)]
    pub(super) fn symmetric(&self, i_cmd: V, sign: V, speed: V) -> (V, V::Mask) {
        let zero = V::splat(0.0);
        let back_emf = self.k_over_r * speed;
        let upper = self.v_over_r - back_emf;
        let lower = -self.v_over_r - back_emf;
        let high = i_cmd.gt(upper);
        let low = i_cmd.lt(lower);
        let current = i_cmd.min_lt(upper).max_gt(lower);
        // The torque's sign is +1 above the limit, −1 below it, else the command's, and the
        // gearbox drives forward where speed·sign ≥ 0. For ±1 that product is ±speed
        // exactly, so the product with the chosen sign need not be on the speed's
        // dependency chain: the limits' masks choose among speed, −speed and speed·sign,
        // compared once. (The masks could instead choose among the three compares with 0:
        // which of the two is faster depends on what a blend costs on the core.)
        let commanded = speed * sign;
        let forward = V::select(high, speed, V::select(low, -speed, commanded)).ge(zero);
        (current, forward)
    }

    /// Variant `as_printed`: Eq. 1/3/4 literally — the current is limited only above +θ̇*
    /// (a minimum, as in [`Drive::symmetric`]).
    #[inline(always)]
    pub(super) fn printed_limit(&self, i_cmd: V, speed: V) -> V {
        let upper = self.v_over_r - self.k_over_r * speed;
        i_cmd.min_lt(upper)
    }

    /// dω/dt of an SEA's joint-side rest angle (Eq. 2 divided by n).
    #[inline(always)]
    pub(super) fn sea_acceleration(&self, current: V, speed: V, tau: V, forward: V::Mask) -> V {
        let reflected = tau
            * V::select_flip(
                forward,
                self.inv_eta_forward_n,
                self.inv_eta_back_n,
                self.inv_eta_n_flip,
            );
        (self.torque_constant * current - self.damping * speed - reflected) * self.inv_j_n
    }
}

/// 1, −1 or 0 as `x` is positive, negative or neither: the torque's direction a commanded
/// current asks for (§5).
pub(super) fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::{Drive, Real};
    use crate::model::kernel::layout::Columns;
    use crate::model::robot::Robot;

    /// A command, its sign and a speed.
    type Case = (f64, f64, f64);
    /// The current's bits and whether the gearbox drives forward.
    type Got = (u64, bool);

    /// What [`Drive::symmetric`] computes, written as §5 reads: the current clamped to the
    /// voltage limits, and the gearbox forward where speed·(the torque's sign) ≥ 0.
    fn literal(drive: &Drive<f64>, i_cmd: f64, sign: f64, speed: f64) -> Got {
        let back_emf = drive.k_over_r * speed;
        let (upper, lower) = (drive.v_over_r - back_emf, -drive.v_over_r - back_emf);
        let (high, low) = (i_cmd > upper, i_cmd < lower);
        let current = i_cmd.min_lt(upper).max_gt(lower);
        let torque_sign = if high {
            1.0
        } else if low {
            -1.0
        } else {
            sign
        };
        (current.to_bits(), speed * torque_sign >= 0.0)
    }

    /// Commands, signs and speeds around the limits, with the zeros, infinities and NaN.
    fn cases(drive: &Drive<f64>) -> Vec<Case> {
        let limit = drive.v_over_r;
        let speeds = [
            0.0,
            -0.0,
            1e-300,
            -1e-300,
            0.5,
            -0.5,
            3.0,
            -3.0,
            1e3,
            -1e3,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        let commands = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            limit,
            -limit,
            2.0 * limit,
            -2.0 * limit,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        let mut cases = Vec::new();
        for &speed in &speeds {
            // The command at the limit this speed sets, and its neighbours.
            let upper = drive.v_over_r - drive.k_over_r * speed;
            let near = [upper, upper.next_up(), upper.next_down()];
            for &i_cmd in commands.iter().chain(&near) {
                for sign in [1.0, -1.0, 0.0, super::sign(i_cmd)] {
                    cases.push((i_cmd, sign, speed));
                }
            }
        }
        cases
    }

    /// The gearbox direction is the literal product's truth in every lane width.
    #[test]
    fn the_gearbox_direction_is_the_literal_one_at_every_width() {
        let robot = Robot::PROTOTYPE;
        for drive in [
            Drive::new(robot.knee_motor, 40.0, robot.v_max),
            Drive::new(robot.hip_motor, 15.0, robot.v_max),
        ] {
            let cases = cases(&drive);
            for &(i_cmd, sign, speed) in &cases {
                let (current, forward) = drive.symmetric(i_cmd, sign, speed);
                assert_eq!(
                    (current.to_bits(), forward),
                    literal(&drive, i_cmd, sign, speed),
                    "scalar at i = {i_cmd}, sign = {sign}, speed = {speed}"
                );
            }
            #[cfg(target_arch = "x86_64")]
            check_vectors(&drive, &cases);
        }
    }

    #[cfg(target_arch = "x86_64")]
    fn check_vectors(drive: &Drive<f64>, cases: &[Case]) {
        use crate::model::lanes::{avx2::F64x4, avx512::F64x8};
        macro_rules! lanes {
            ($name:ident, $feature:literal, $ty:ty, $n:literal) => {
                #[target_feature(enable = $feature)]
                fn $name(drive: &Drive<f64>, chunk: &[Case]) -> [Got; $n] {
                    let mut columns = Drive::<Columns>::default();
                    for i in 0..crate::model::lanes::MAX_LANES {
                        columns.set_column(i, drive);
                    }
                    let lanes = Drive::<$ty>::from_columns(&columns);
                    let (current, forward) = lanes.symmetric(
                        <$ty>::from_fn(|i| chunk[i].0),
                        <$ty>::from_fn(|i| chunk[i].1),
                        <$ty>::from_fn(|i| chunk[i].2),
                    );
                    let forward = <$ty>::bits(forward);
                    std::array::from_fn(|i| (current.lane(i).to_bits(), forward & (1 << i) != 0))
                }
            };
        }
        lanes!(four, "avx2", F64x4, 4);
        lanes!(eight, "avx512f", F64x8, 8);
        // Every chunk of `lanes` cases through one width's `symmetric`, against the literal.
        let check = |width: &str, lanes: usize, symmetric: &dyn Fn(&[Case]) -> Vec<Got>| {
            for chunk in cases.chunks_exact(lanes) {
                for (got, &(i_cmd, sign, speed)) in symmetric(chunk).into_iter().zip(chunk) {
                    assert_eq!(
                        got,
                        literal(drive, i_cmd, sign, speed),
                        "{width} at i = {i_cmd}, sign = {sign}, speed = {speed}"
                    );
                }
            }
        };
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: AVX2 was detected above.
            check("AVX2", 4, &|chunk| unsafe { four(drive, chunk) }.to_vec());
        } else {
            eprintln!("skipped: this CPU has no avx2");
        }
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: AVX-512F was detected above.
            check("AVX-512", 8, &|chunk| {
                unsafe { eight(drive, chunk) }.to_vec()
            });
        } else {
            eprintln!("skipped: this CPU has no avx512f");
        }
    }
}
