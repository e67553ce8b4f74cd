//! The robot as a parameter (`docs/model.md`, "The robot"): unequal links checked as the
//! equal ones are (central differences, J⁻ᵀτ from nalgebra, energy conservation of a lossless
//! stance), the prototype's bits recorded before robots existed, robots in lanes, and the
//! validation of robot JSON.

use evojump::model::kinematics::{self, Pose};
use evojump::model::{
    EndReason, Genome, Jump, Lanes, Leg, Motor, Robot, RobotInput, Trajectory, Variant,
    simulate_batch_with,
};
use evojump::problem::Evaluation;
use nalgebra::{Matrix2, Vector2};

use crate::support::numeric::{FD_TOLERANCE, assert_close, central_difference, lossless};

const G: f64 = 9.81;

/// A thigh longer than the shank, the other way round, nearly equal, and the prototype's
/// equal links (whose offset-foot steps use the same algebraic kinematics).
const LINKS: [(f64, f64); 4] = [(0.16, 0.12), (0.11, 0.19), (0.14, 0.1397), (0.1397, 0.1397)];

fn robot(l_t: f64, l_s: f64) -> Robot {
    Robot {
        l_t,
        l_s,
        ..Robot::PROTOTYPE
    }
}

// ---------------------------------------------------------------------------------------------
// Kinematics of unequal links.

/// Heights at which a leg with these links and foot offset is comfortably valid.
fn heights(l_t: f64, l_s: f64, x_f: f64) -> Vec<f64> {
    let low = (l_t - l_s).abs() + 0.02;
    let high = l_t + l_s - 0.01;
    (1..=6)
        .map(|i| low + (high - low) * f64::from(i) / 7.0)
        .map(|d: f64| (d * d - x_f * x_f).sqrt())
        .filter(|y| y.is_finite() && *y > 0.01)
        .collect()
}

/// The kernel's per-step kinematics of any leg that is not the centred equal-link case.
fn pose(l_t: f64, l_s: f64, x_f: f64, y: f64) -> Pose {
    kinematics::pose_algebraic(l_t, l_s, x_f, y)
        .unwrap_or_else(|e| panic!("l_t = {l_t}, l_s = {l_s}, x_f = {x_f}, y = {y}: {e:?}"))
}

#[test]
fn unequal_links_close_the_chain_and_alpha_beta_alpha_prime_are_derivatives() {
    for (l_t, l_s) in LINKS {
        for x_f in [0.0, 0.03, -0.05] {
            for y in heights(l_t, l_s, x_f) {
                let p = pose(l_t, l_s, x_f, y);
                let what =
                    |name: &str| format!("l_t = {l_t}, l_s = {l_s}, x_f = {x_f}, y = {y}: {name}");
                // hip − foot = l_t·u(θ_t) + l_s·u(θ_s) = (−x_f, y), knee bent (θ_t > θ_s).
                let x = l_t * p.theta_t.sin() + l_s * p.theta_s.sin();
                let h = l_t * p.theta_t.cos() + l_s * p.theta_s.cos();
                assert!((x + x_f).abs() < 1e-12, "{}", what("x closes"));
                assert!((h - y).abs() < 1e-12, "{}", what("y closes"));
                assert!(p.theta_t > p.theta_s, "{}", what("knee bends forwards"));
                let theta_t = |y| pose(l_t, l_s, x_f, y).theta_t;
                let theta_s = |y| pose(l_t, l_s, x_f, y).theta_s;
                let alpha = |y| pose(l_t, l_s, x_f, y).alpha;
                assert_close(
                    &what("α"),
                    p.alpha,
                    central_difference(theta_t, y),
                    FD_TOLERANCE,
                    1e-3,
                );
                assert_close(
                    &what("β"),
                    p.beta,
                    central_difference(theta_s, y),
                    FD_TOLERANCE,
                    1e-3,
                );
                assert_close(
                    &what("α'"),
                    p.alpha_prime,
                    central_difference(alpha, y),
                    1e-5,
                    1.0,
                );
            }
        }
    }
}

#[test]
fn unequal_links_ground_forces_are_the_inverse_jacobian_transpose() {
    for (l_t, l_s) in LINKS {
        for x_f in [0.0, 0.04, -0.02] {
            for y in heights(l_t, l_s, x_f) {
                let p = pose(l_t, l_s, x_f, y);
                let (sin_t, cos_t) = p.theta_t.sin_cos();
                let (sin_s, cos_s) = p.theta_s.sin_cos();
                // J = ∂(hip − foot)/∂(θ_t, θ_s) for hip − foot = l_t·u(θ_t) + l_s·u(θ_s).
                let jacobian = Matrix2::new(l_t * cos_t, l_s * cos_s, -l_t * sin_t, -l_s * sin_s);
                let inverse_transpose = jacobian.transpose().try_inverse().expect("regular");
                for (tau_t, tau_s) in [(1.0, 0.0), (0.0, 1.0), (-3.0, 7.5), (12.0, -20.0)] {
                    let force = inverse_transpose * Vector2::new(tau_t, tau_s);
                    let scale = inverse_transpose.abs().max() * f64::max(tau_t.abs(), tau_s.abs());
                    for (name, actual, expected) in [
                        ("f_x", p.f_x(tau_t, tau_s), force.x),
                        ("f_y", p.f_y(tau_t, tau_s), force.y),
                    ] {
                        assert!(
                            (actual - expected).abs() <= 1e-12 * scale,
                            "l_t = {l_t}, l_s = {l_s}, x_f = {x_f}, y = {y}, τ = ({tau_t}, \
                             {tau_s}): {name} = {actual:e}, J⁻ᵀτ gives {expected:e}"
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn the_algebraic_kinematics_equal_libms_for_equal_links_to_rounding() {
    let l = 0.1397;
    for x_f in [0.0, 0.01, -0.03, 0.06, -0.1] {
        for k in 1..200 {
            let c = 0.02 + 0.96 * f64::from(k) / 200.0;
            let d: f64 = 2.0 * l * c;
            let y = (d * d - x_f * x_f).sqrt();
            if y.is_nan() || y <= 0.005 {
                continue;
            }
            let libm = kinematics::pose(x_f, y).unwrap();
            let ours = pose(l, l, x_f, y);
            for (name, a, e, floor) in [
                ("θ_t", ours.theta_t, libm.theta_t, 1.0),
                ("θ_s", ours.theta_s, libm.theta_s, 1.0),
                ("α", ours.alpha, libm.alpha, 1.0),
                ("β", ours.beta, libm.beta, 1.0),
                ("α'", ours.alpha_prime, libm.alpha_prime, 10.0),
                ("f_x/τ_t", ours.fx_t, libm.fx_t, 1.0),
                ("f_x/τ_s", ours.fx_s, libm.fx_s, 1.0),
            ] {
                assert_close(&format!("x_f = {x_f}, y = {y}: {name}"), a, e, 1e-11, floor);
            }
        }
    }
}

#[test]
fn unequal_links_validity_follows_the_distance_bounds() {
    let (l_t, l_s) = (0.16, 0.12);
    let total = l_t + l_s;
    // Fully extended at d ≥ (l_t + l_s)(1 − 10⁻⁴), collapsed at d ≤ |l_t − l_s| + 10⁻³·(l_t + l_s).
    assert!(kinematics::pose_of(l_t, l_s, 0.0, total * (1.0 - 0.5e-4)).is_err());
    assert!(kinematics::pose_of(l_t, l_s, 0.0, total * (1.0 - 2e-4)).is_ok());
    assert!(kinematics::pose_of(l_t, l_s, 0.0, 0.04 + 0.5e-3 * total).is_err());
    assert!(kinematics::pose_of(l_t, l_s, 0.0, 0.04 + 2e-3 * total).is_ok());
    assert!(kinematics::pose_of(l_t, l_s, 0.03, -0.1).is_err());
}

#[test]
fn nearly_equal_links_jump_like_equal_links() {
    // The unequal formulas and the equal-link ones (trig-free at x_f = 0) must meet.
    let genome = Genome {
        i_h: Some(vec![-7.5]),
        i_k: Some(vec![12.0]),
        ..Genome::prototype(0.119)
    };
    for x_f0 in [0.0, 0.02] {
        let genome = Genome {
            x_f0,
            ..genome.clone()
        };
        let equal = Leg::with_robot(&genome, Variant::Default, &Robot::PROTOTYPE)
            .unwrap()
            .simulate();
        let nearly = robot(0.1397, 0.1397 * (1.0 + 1e-12));
        let unequal = Leg::with_robot(&genome, Variant::Default, &nearly)
            .unwrap()
            .simulate();
        assert_eq!(equal.end_reason, unequal.end_reason);
        assert_close("height", unequal.height_m, equal.height_m, 1e-7, 1.0);
        assert_close("energy", unequal.energy_j, equal.energy_j, 1e-6, 1.0);
        assert_close("slip", unequal.slip_time_s, equal.slip_time_s, 1e-6, 1e-2);
    }
}

// ---------------------------------------------------------------------------------------------
// Energy of a lossless stance on an unequal leg: with η = 1 and B = 0 the motors' work
// Σ K·i·w equals the change of the leg's energy (body, springs, rotors). Explicit Euler is first
// order, so the imbalance over a fixed time halves with Δt; a non-conservative error in the
// dynamics (a wrong α' in the rigid hip's Coriolis term, a wrong β) does not shrink with Δt.

/// (E(t) − E(0) − W(t), E(0), the stance's end) at `t_end` for `genome` on `robot` with step
/// `dt`; W is the motors' work, summed as Euler applies it (left rectangles).
fn energy_imbalance(genome: &Genome, base: &Robot, dt: f64, t_end: f64) -> (f64, f64, f64) {
    let robot = Robot {
        dt,
        knee_motor: lossless(base.knee_motor),
        hip_motor: lossless(base.hip_motor),
        hip_sea_motor: lossless(base.hip_sea_motor),
        ..*base
    };
    let leg = Leg::with_robot(genome, Variant::Default, &robot).unwrap();
    let mut trajectory = Trajectory::every(1);
    let jump = leg.simulate_with(&mut trajectory);
    let samples = &trajectory.samples;
    let steps = (t_end / dt).round() as usize;
    assert!(
        samples.len() > steps + 1,
        "the stance ended ({:?} at {} s) before {t_end} s",
        jump.end_reason,
        jump.end_time_s
    );
    let (m, knee, hip) = (robot.m_b, robot.knee_motor, robot.hip(genome.rho));
    let (n_k, n_h) = (genome.n_k, genome.n_h);
    // (energy, motor power) at sample n.
    let at = |n: usize| {
        let (s, next) = (samples[n], samples[n + 1]);
        let w_k = n_k * (next.theta_k - s.theta_k) / dt;
        let p = pose(robot.l_t, robot.l_s, genome.x_f0, s.y);
        let mut e = 0.5 * m * s.y_dot * s.y_dot
            + m * G * s.y
            + 0.5 * genome.k_s * (s.theta_k - s.theta_s).powi(2)
            + 0.5 * knee.inertia * w_k * w_k;
        let w_h = if genome.rho == 1 {
            let w_h = n_h * (next.theta_h - s.theta_h) / dt;
            e += 0.5 * genome.k_t * (s.theta_h - s.theta_t).powi(2);
            w_h
        } else {
            n_h * p.alpha * s.y_dot
        };
        e += 0.5 * hip.inertia * w_h * w_h;
        let power = knee.torque_constant * s.i_k * w_k + hip.torque_constant * s.i_h * w_h;
        (e, power)
    };
    let work: f64 = (0..steps).map(|n| dt * at(n).1).sum();
    let e0 = at(0).0;
    (at(steps).0 - e0 - work, e0, jump.end_time_s)
}

#[test]
fn a_lossless_unequal_leg_balances_motor_work_and_energy_to_first_order_in_dt() {
    let cases = [
        // (l_t, l_s, genome): a rigid hip whose reflected inertia n_h²·α²·J and its Coriolis
        // term are a large part of the dynamics, and a hip SEA; both with the foot offset.
        (
            0.16,
            0.12,
            Genome {
                x_f0: 0.01,
                i_h: Some(vec![-2.0]),
                i_k: Some(vec![5.0]),
                n_h: 150.0,
                ..Genome::prototype(0.15)
            },
        ),
        (
            0.11,
            0.18,
            Genome {
                x_f0: -0.02,
                i_h: Some(vec![-6.0]),
                i_k: Some(vec![8.0]),
                rho: 1,
                n_h: 50.0,
                k_t: 40.0,
                k_s: 25.0,
                ..Genome::prototype(0.16)
            },
        ),
    ];
    for (l_t, l_s, genome) in cases {
        let base = robot(l_t, l_s);
        let (_, _, end) = energy_imbalance(&genome, &base, 1e-4, 0.0);
        let t_end = (0.8 * end * 1000.0).floor() / 1000.0;
        let (coarse, e0, _) = energy_imbalance(&genome, &base, 1e-4, t_end);
        let (fine, _, _) = energy_imbalance(&genome, &base, 5e-5, t_end);
        let label = format!(
            "l_t = {l_t}, l_s = {l_s}, rho = {}, over {t_end} s",
            genome.rho
        );
        eprintln!(
            "{label}: E0 = {e0} J, imbalance {coarse:e} J at Δt = 0.1 ms, {fine:e} J at 0.05 ms"
        );
        assert!(t_end > 0.02, "{label}: the stance is too short");
        assert!(
            coarse.abs() < 1e-2 * e0.abs(),
            "{label}: imbalance {coarse:e} J of {e0} J"
        );
        let ratio = coarse / fine;
        assert!(
            (1.8..=2.2).contains(&ratio),
            "{label}: imbalance {coarse:e} J at Δt = 0.1 ms, {fine:e} J at 0.05 ms (ratio \
             {ratio}): not first order in Δt"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// The prototype: the same bits as before robots existed.

/// `tests/data/prototype-bits.jsonl`: published and random genomes (`gen_genomes.py --seed 7
/// --n 400`) with their evaluations under both variants, written by the binary before the
/// robot became a parameter. With the foot under the hip the bits are the same; with the foot
/// offset the kernel now steps with the algebraic kinematics (our own `asin` and `acos` in
/// the lanes, where libm's were called lane by lane), which moves results at the rounding
/// level only: the same end, the height, fitness and lowest point within 1e-9 relative, the
/// totals (energy, slip) within 1e-4.
#[test]
fn the_prototype_gives_the_bits_recorded_before_robots() {
    let text = include_str!("../data/prototype-bits.jsonl");
    let mut checked = 0;
    for (n, line) in text.lines().enumerate() {
        let record: serde_json::Value = serde_json::from_str(line).unwrap();
        let genome: Genome = serde_json::from_value(record["genome"].clone()).unwrap();
        for (variant, key) in [
            (Variant::Default, "default"),
            (Variant::AsPrinted, "as_printed"),
        ] {
            let expected: Evaluation = serde_json::from_value(record[key].clone()).unwrap();
            let jump = Leg::new(&genome, variant).unwrap().simulate();
            let actual = Evaluation::of(&jump, false);
            let bits = |e: &Evaluation| serde_json::to_string(e).unwrap();
            let line = n + 1;
            if genome.x_f0 == 0.0 {
                // Every recorded field (quantities added since are not in the recording).
                let actual_json = serde_json::to_value(&actual).unwrap();
                for (key, value) in record[key].as_object().unwrap() {
                    assert_eq!(&actual_json[key], value, "line {line}: {variant:?} {key}");
                }
            } else {
                assert_eq!(
                    actual.end_reason, expected.end_reason,
                    "line {line}: {variant:?}"
                );
                // Totals over a whole 1.5 s timeout (energy, slip time) gather more rounding
                // than the jump's outcome.
                for (name, a, e, tolerance) in [
                    ("height", actual.height, expected.height, 1e-9),
                    ("fitness", actual.fitness, expected.fitness, 1e-9),
                    ("y_min", actual.y_min, expected.y_min, 1e-9),
                    ("energy", actual.energy_used, expected.energy_used, 1e-4),
                    ("slip", actual.slip_fraction, expected.slip_fraction, 1e-4),
                ] {
                    assert!(
                        (a - e).abs() <= tolerance * e.abs().max(1e-3),
                        "line {line}: {variant:?} {name} {a} vs {e} recorded"
                    );
                }
            }
            // The batch kernel gives the single jump's bits at every width.
            let legs = vec![Leg::new(&genome, variant).unwrap(); 3];
            for lanes in [Lanes::Auto, Lanes::Four, Lanes::Scalar] {
                let batch = simulate_batch_with(&legs, lanes);
                assert_eq!(bits(&Evaluation::of(&batch[2], false)), bits(&actual));
            }
            checked += 1;
        }
    }
    assert!(checked >= 800, "only {checked} recorded evaluations");
}

// ---------------------------------------------------------------------------------------------
// Robots in lanes: a batch mixing robots gives each leg its own jump, bit for bit.

fn jump_bits(jump: &Jump) -> String {
    serde_json::to_string(&Evaluation::of(jump, true)).unwrap()
}

#[test]
fn batches_of_mixed_robots_equal_single_jumps_bitwise() {
    let robots = [
        Robot::PROTOTYPE,
        Robot {
            m_b: 6.0,
            l_s: 0.16,
            ..Robot::PROTOTYPE
        },
        Robot {
            l_t: 0.12,
            l_s: 0.12,
            v_max: 24.0,
            mu: 0.8,
            dt: 5e-5,
            ..Robot::PROTOTYPE
        },
        Robot {
            hip_motor: Motor {
                eta_backdrive: 0.77,
                ..Motor::EC32
            },
            t_max: 0.3,
            ..Robot::PROTOTYPE
        },
    ];
    // Enough legs of each kind (the links, the foot, the hip) that every lane of the widest
    // lane group is refilled several times, the SEA hip on every other round of the robots.
    let mut legs = Vec::new();
    for (i, robot) in robots.iter().cycle().take(160).enumerate() {
        let x = i as f64;
        let genome = Genome {
            rho: u8::from((i / 4) % 2 == 1),
            k_t: if (i / 4) % 2 == 1 { 150.0 } else { 0.0 },
            x_f0: if i % 3 == 0 {
                0.0
            } else {
                0.01 * (x % 5.0 - 2.0)
            },
            i_h: Some(vec![1.0 - x % 4.0, -7.5]),
            t_h: vec![0.05 + 0.01 * (x % 7.0)],
            i_k: Some(vec![2.0, 12.0]),
            t_k: vec![0.06 + 0.01 * (x % 5.0)],
            ..Genome::prototype(0.1 + 0.003 * (x % 11.0))
        };
        if let Ok(leg) = Leg::with_robot(&genome, Variant::Default, robot) {
            legs.push(leg);
        }
    }
    assert!(legs.len() > 140, "{} legs", legs.len());
    let single: Vec<String> = legs.iter().map(|l| jump_bits(&l.simulate())).collect();
    for lanes in [Lanes::Auto, Lanes::Four, Lanes::Scalar] {
        let batch: Vec<String> = simulate_batch_with(&legs, lanes)
            .iter()
            .map(jump_bits)
            .collect();
        assert_eq!(batch, single, "{lanes:?}");
    }
    // Δt and t_max of each robot reach the jump: the short t_max times out early or lifts off
    // before it.
    let short = Leg::with_robot(&Genome::prototype(0.119), Variant::Default, &robots[3])
        .unwrap()
        .simulate();
    assert!(short.end_time_s <= 0.3 + 1e-12, "{short:?}");
}

/// A batch long enough that the AVX2 kernel steps two lane groups as one for the centred
/// rigid hip too (`kernel::run_avx2`'s long batches: some 1 370 of these legs are of that
/// kind) gives each leg its own jump's bits.
#[test]
fn long_batches_equal_single_jumps_bitwise() {
    let legs: Vec<Leg> = (0..2000)
        .map(|i| {
            let x = f64::from(i);
            let genome = Genome {
                x_f0: if i % 5 == 0 { 0.02 } else { 0.0 },
                rho: u8::from(i % 7 == 0),
                k_t: if i % 7 == 0 { 150.0 } else { 0.0 },
                i_h: Some(vec![1.0 - x % 4.0, -7.5]),
                t_h: vec![0.05 + 0.003 * (x % 17.0)],
                i_k: Some(vec![2.0 + x % 3.0, 12.0]),
                t_k: vec![0.06 + 0.002 * (x % 13.0)],
                ..Genome::prototype(0.1 + 0.0007 * (x % 101.0))
            };
            Leg::new(&genome, Variant::Default).unwrap()
        })
        .collect();
    let single: Vec<String> = legs.iter().map(|l| jump_bits(&l.simulate())).collect();
    for lanes in [Lanes::Auto, Lanes::Four] {
        let batch: Vec<String> = simulate_batch_with(&legs, lanes)
            .iter()
            .map(jump_bits)
            .collect();
        assert_eq!(batch, single, "{lanes:?}");
    }
}

#[test]
fn a_heavier_body_and_a_longer_shank_change_the_jump() {
    let genome = Genome {
        i_h: Some(vec![-7.5]),
        i_k: Some(vec![12.0]),
        ..Genome::prototype(0.119)
    };
    let base = Leg::new(&genome, Variant::Default).unwrap().simulate();
    let heavy = Leg::with_robot(
        &genome,
        Variant::Default,
        &Robot {
            m_b: 6.0,
            ..Robot::PROTOTYPE
        },
    )
    .unwrap()
    .simulate();
    assert_eq!(heavy.end_reason, EndReason::Liftoff);
    assert!(heavy.height_m < base.height_m, "{heavy:?} vs {base:?}");
    let long = Leg::with_robot(&genome, Variant::Default, &robot(0.1397, 0.16))
        .unwrap()
        .simulate();
    assert_eq!(long.leg_length_m, 0.1397 + 0.16);
    assert!(
        (long.foot_clearance_m() - (long.height_m - 0.2997)).abs() < 1e-12,
        "{long:?}"
    );
}

// ---------------------------------------------------------------------------------------------
// Robot JSON.

fn resolve(json: &str) -> Result<Robot, (String, String)> {
    let input: RobotInput =
        serde_json::from_str(json).map_err(|e| ("json".into(), e.to_string()))?;
    input.resolve("robot.").map_err(|e| (e.field, e.message))
}

#[test]
fn robot_json_fills_in_the_prototype_and_names_motors() {
    assert_eq!(resolve("{}").unwrap(), Robot::PROTOTYPE);
    let robot =
        resolve(r#"{"m_b": 6, "l_s": 0.16, "hip_motor": "EC40", "knee_motor": {"eta_b": 0.5}}"#)
            .unwrap();
    assert_eq!(robot.m_b, 6.0);
    assert_eq!(robot.l_s, 0.16);
    assert_eq!(robot.hip_motor, Motor::EC40);
    assert_eq!(
        robot.knee_motor,
        Motor {
            eta_backdrive: 0.5,
            ..Motor::EC40
        }
    );
    // The explicit form resolves to the same robot, bit for bit, and differences are named.
    let explicit = serde_json::to_string(&robot.to_input()).unwrap();
    assert_eq!(resolve(&explicit).unwrap(), robot);
    let printed = serde_json::to_string(&robot).unwrap();
    assert_eq!(resolve(&printed).unwrap(), robot);
    let changed: Vec<String> = robot
        .differences(&Robot::PROTOTYPE)
        .into_iter()
        .map(|(field, _, _)| field)
        .collect();
    assert!(
        changed.starts_with(&["m_b".to_string(), "l_s".to_string()]),
        "{changed:?}"
    );
    assert!(
        changed.contains(&"knee_motor.eta_b".to_string()),
        "{changed:?}"
    );
    // The prototype's η_b is η_f/2, so a back-driven gearbox uses 2/η_f.
    assert_eq!(Motor::EC32.eta_back(), 2.0 / 0.70);
    assert_eq!(Motor::EC40.eta_back(), 2.0 / 0.75);
}

#[test]
fn bad_robots_name_the_field_and_the_rule() {
    for (json, field, words) in [
        (r#"{"m_b": 0}"#, "robot.m_b", "greater than 0"),
        (r#"{"m_b": -4}"#, "robot.m_b", "greater than 0"),
        (r#"{"l_t": 0}"#, "robot.l_t", "[0.01, 10] m"),
        (r#"{"l_s": -0.1}"#, "robot.l_s", "[0.01, 10] m"),
        (r#"{"l_t": 0.0099}"#, "robot.l_t", "[0.01, 10] m"),
        (r#"{"l_s": 10.5}"#, "robot.l_s", "[0.01, 10] m"),
        (r#"{"V_max": 0}"#, "robot.V_max", "greater than 0"),
        (r#"{"mu": -0.1}"#, "robot.mu", "negative"),
        (r#"{"psi_min": 4}"#, "robot.psi_min", "[0, 3.14"),
        (r#"{"theta_max": 0}"#, "robot.theta_max", "(0, 3.14"),
        (r#"{"theta_min": 0.5}"#, "robot.theta_min", "[-3.14"),
        (r#"{"dt": 1e-7}"#, "robot.dt", "[0.000001, 0.001]"),
        (r#"{"dt": 0.01}"#, "robot.dt", "[0.000001, 0.001]"),
        (r#"{"t_max": 0}"#, "robot.t_max", "[0.001, 10]"),
        (r#"{"t_max": 0.0009}"#, "robot.t_max", "[0.001, 10]"),
        (r#"{"t_max": 11}"#, "robot.t_max", "[0.001, 10]"),
        (
            r#"{"knee_motor": {"J": 0}}"#,
            "robot.knee_motor.J",
            "greater than 0",
        ),
        (
            r#"{"hip_motor": {"R": -1}}"#,
            "robot.hip_motor.R",
            "greater than 0",
        ),
        (
            r#"{"hip_sea_motor": {"eta_f": 1.2}}"#,
            "robot.hip_sea_motor.eta_f",
            "(0, 1]",
        ),
        (
            r#"{"hip_motor": {"eta_b": 0}}"#,
            "robot.hip_motor.eta_b",
            "(0, 1]",
        ),
        (
            r#"{"hip_motor": {"I_max": 0}}"#,
            "robot.hip_motor.I_max",
            "greater than 0",
        ),
        (
            r#"{"knee_motor": {"K": 0}}"#,
            "robot.knee_motor.K",
            "greater than 0",
        ),
    ] {
        let (got_field, message) = resolve(json).expect_err(json);
        assert_eq!(got_field, field, "{json}: {message}");
        assert!(
            message.contains(words),
            "{json}: {message:?} should say {words:?}"
        );
    }
    for json in [
        r#"{"mass": 4}"#,
        r#"{"knee_motor": "EC45"}"#,
        r#"{"knee_motor": {"inertia": 1e-6}}"#,
        r#"{"knee_motor": 3}"#,
    ] {
        let (field, message) = resolve(json).expect_err(json);
        assert_eq!(field, "json", "{json}: {message}");
    }
}

#[test]
fn a_robot_that_makes_a_genome_impossible_is_refused_with_the_field() {
    // A stiff knee SEA that the prototype's Δt handles but a coarse Δt cannot.
    let genome = Genome {
        n_k: 5.0,
        k_s: 500.0,
        ..Genome::prototype(0.12)
    };
    assert!(Leg::with_robot(&genome, Variant::Default, &Robot::PROTOTYPE).is_ok());
    let coarse = Robot {
        dt: 1e-3,
        ..Robot::PROTOTYPE
    };
    let error = Leg::with_robot(&genome, Variant::Default, &coarse).unwrap_err();
    assert_eq!(error.field, "K_s", "{error}");
    // A start height beyond a short leg.
    let short = robot(0.1, 0.1);
    let error = Leg::with_robot(&Genome::prototype(0.25), Variant::Default, &short).unwrap_err();
    assert_eq!(error.field, "y_b0", "{error}");
    // A time stamp beyond t_max.
    let brief = Robot {
        t_max: 0.2,
        ..Robot::PROTOTYPE
    };
    let genome = Genome {
        i_h: Some(vec![0.0, -7.5]),
        t_h: vec![0.3],
        ..Genome::prototype(0.12)
    };
    let error = Leg::with_robot(&genome, Variant::Default, &brief).unwrap_err();
    assert_eq!(error.field, "t_h[0]", "{error}");
    // A genome's own robot is validated with it.
    let genome: Genome = serde_json::from_str(r#"{"y_b0": 0.12, "robot": {"m_b": 0}}"#).unwrap();
    let error = Leg::new(&genome, Variant::Default).unwrap_err();
    assert_eq!(error.field, "robot.m_b", "{error}");
}

#[test]
fn no_robot_ever_gives_a_nan() {
    // Extremes inside the bounds: a feather on long legs with a tiny Δt, a heavy body on short
    // ones with a coarse Δt and weak motors.
    let extremes = [
        Robot {
            m_b: 0.05,
            l_t: 0.5,
            l_s: 0.2,
            dt: 1e-6,
            t_max: 0.05,
            ..Robot::PROTOTYPE
        },
        Robot {
            m_b: 80.0,
            l_t: 0.05,
            l_s: 0.07,
            dt: 1e-3,
            v_max: 1.0,
            ..Robot::PROTOTYPE
        },
    ];
    for robot in extremes {
        for y in [0.03, 0.06, 0.1, 0.3, 0.6] {
            for x_f0 in [0.0, 0.02] {
                let genome = Genome {
                    x_f0,
                    ..Genome::prototype(y)
                };
                if let Ok(leg) = Leg::with_robot(&genome, Variant::Default, &robot) {
                    let e = Evaluation::of(&leg.simulate(), true);
                    let text = serde_json::to_string(&e).unwrap();
                    for value in [e.height, e.fitness, e.energy_used, e.y_min, e.slip_fraction] {
                        assert!(value.is_finite(), "{robot:?} y = {y}: {text}");
                    }
                }
            }
        }
    }
}
