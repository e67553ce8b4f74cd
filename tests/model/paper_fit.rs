//! The `paper-fit` robot (`docs/model.md`, "The paper-fit robot") gives the numbers it was
//! fitted to under the `default` variant, and the jump-mode rule (`docs/model.md`, "Jump
//! modes") names the published genomes as the paper does.

use evojump::model::{EndReason, Leg, PAPER_FIT_N_H, Robot, Variant};
use evojump::problem::mode::{self, classify};
use evojump::problem::{Evaluation, JumpMode, published};

fn paper_fit(name: &str) -> Evaluation {
    let genome = published::genome_with_n_h(name, PAPER_FIT_N_H).expect("a published genome");
    let leg = Leg::with_robot(&genome, Variant::Default, &Robot::PAPER_FIT).expect("simulable");
    Evaluation::simulate(&leg, false)
}

fn near(what: &str, got: f64, expected: f64, tolerance: f64) {
    assert!(
        (got - expected).abs() <= tolerance,
        "{what}: got {got}, expected {expected} ± {tolerance}"
    );
}

#[test]
fn paper_fit_is_the_prototype_but_for_mass_voltage_and_the_rigid_hip_motor() {
    let changed: Vec<String> = Robot::PAPER_FIT
        .differences(&Robot::PROTOTYPE)
        .into_iter()
        .map(|(field, _, _)| field)
        .collect();
    assert_eq!(
        changed,
        [
            "m_b",
            "V_max",
            "hip_motor.J",
            "hip_motor.eta_f",
            "hip_motor.eta_b",
            "hip_motor.K",
            "hip_motor.R"
        ]
    );
    assert_eq!(Robot::named("paper-fit").map(|n| n.n_h), Some(31.54));
    assert_eq!(
        Robot::named("prototype").map(|n| n.robot),
        Some(Robot::PROTOTYPE)
    );
    assert_eq!(Robot::named("nope"), None);
}

#[test]
fn paper_fit_gives_the_four_fitted_heights() {
    for (name, height) in [
        ("crouch", 0.6697),
        ("cmj", 0.7516),
        ("catapult", 0.7571),
        ("sea", 1.1237),
    ] {
        let jump = paper_fit(name);
        assert_eq!(jump.end_reason, "liftoff", "{name}");
        near(&format!("{name} height"), jump.height, height, 0.00005);
    }
}

#[test]
fn paper_fit_heights_lie_within_one_percent_of_the_paper() {
    for name in published::NAMES {
        let paper = published::reported_genome(name).unwrap().height.unwrap();
        let got = paper_fit(name).height;
        assert!(
            ((got - paper) / paper).abs() < 0.0094,
            "{name}: {got} vs paper {paper}"
        );
    }
}

#[test]
fn paper_fit_gives_the_fitted_energies_and_a_cmj_on_the_knee_stop() {
    near("CMJ energy", paper_fit("cmj").energy_used, 32.52, 0.005);
    near(
        "catapult energy",
        paper_fit("catapult").energy_used,
        37.24,
        0.005,
    );
    let cmj = paper_fit("cmj");
    near("CMJ y_min", cmj.y_min, 0.1211, 0.00005);
    // It bottoms on the knee stop (y = 0.11918 m) without going through it.
    assert!(cmj.y_min > Robot::PAPER_FIT.knee_stop_height());
    assert!(cmj.y_min - Robot::PAPER_FIT.knee_stop_height() < 0.002);
}

#[test]
fn the_published_genomes_are_classified_as_the_paper_names_them() {
    let expected = [
        ("crouch", JumpMode::Crouch),
        ("cmj", JumpMode::Countermovement),
        ("catapult", JumpMode::Catapult),
        ("sea", JumpMode::Crouch),
    ];
    for (robot, n_h) in [(Robot::PROTOTYPE, 33.0), (Robot::PAPER_FIT, PAPER_FIT_N_H)] {
        for variant in [Variant::Default, Variant::AsPrinted] {
            for (name, mode) in expected {
                let genome = published::genome_with_n_h(name, n_h).unwrap();
                let leg = Leg::with_robot(&genome, variant, &robot).unwrap();
                let (jump, got) = mode::simulate(&leg);
                assert_eq!(jump.end_reason, EndReason::Liftoff);
                assert_eq!(got, mode, "{name}, {variant:?}, m_b {}", robot.m_b);
            }
        }
    }
}

#[test]
fn the_mode_rule_follows_the_dip_and_the_knee_spring() {
    // (y_b0, τ_s0, y_min, τ_s at y_min) → mode
    let cases = [
        ((0.119, 5.0, 0.119, 5.0), JumpMode::Crouch),
        ((0.130, 5.0, 0.1285, 20.0), JumpMode::Crouch),
        ((0.127, 4.9, 0.1186, 19.4), JumpMode::Catapult),
        ((0.127, 4.9, 0.1186, 5.0), JumpMode::Countermovement),
        ((0.267, 1.6, 0.1767, 5.4), JumpMode::Countermovement),
        ((0.150, 4.0, 0.1195, 30.0), JumpMode::Countermovement),
    ];
    for ((y_b0, tau_s0, y_min, tau_low), mode) in cases {
        assert_eq!(
            classify(y_b0, tau_s0, y_min, tau_low),
            mode,
            "{y_b0} {y_min}"
        );
    }
}

#[test]
fn a_stance_that_does_not_jump_has_no_mode() {
    // No current: the body sinks and the foot unloads on the way down (a "liftoff" at
    // negative speed, top of flight below the start).
    let relaxed = evojump::model::Genome {
        i_h: Some(vec![0.0]),
        i_k: Some(vec![0.0]),
        ..evojump::model::Genome::prototype(0.2)
    };
    let leg = Leg::new(&relaxed, Variant::Default).unwrap();
    let (jump, got) = mode::simulate(&leg);
    assert!(
        jump.end_reason != EndReason::Liftoff || jump.height_m <= relaxed.y_b0,
        "{jump:?}"
    );
    assert_eq!(got, JumpMode::None, "{jump:?}");
}
