//! The published genomes reproduce their reference values (`docs/model.md`, "Variants" and "How faithful") under both
//! variants.

use evojump::model::{EndReason, Genome, Leg, Robot, Variant};

fn published(name: &str) -> Genome {
    evojump::problem::published::genome(name).expect("a published genome")
}

fn crouch() -> Genome {
    published("crouch")
}

fn cmj() -> Genome {
    published("cmj")
}

fn catapult() -> Genome {
    published("catapult")
}

fn sea() -> Genome {
    published("sea")
}

/// (genome, default height, as_printed height, default slip fraction, default energy J)
fn check(genome: Genome, default_h: f64, printed_h: f64, slip: f64, energy: f64) {
    let jump = Leg::new(&genome, Variant::Default).unwrap().simulate();
    assert_eq!(jump.end_reason, EndReason::Liftoff);
    assert!(
        (jump.height_m - default_h).abs() <= 0.0005,
        "default height {} vs {default_h}",
        jump.height_m
    );
    assert!(
        (jump.slip_fraction() - slip).abs() <= 0.0005,
        "slip {} vs {slip}",
        jump.slip_fraction()
    );
    assert!(
        (jump.energy_j - energy).abs() <= 0.005,
        "energy {} vs {energy}",
        jump.energy_j
    );
    let printed = Leg::new(&genome, Variant::AsPrinted).unwrap().simulate();
    assert_eq!(printed.end_reason, EndReason::Liftoff);
    assert!(
        (printed.height_m - printed_h).abs() <= 0.0005,
        "as_printed height {} vs {printed_h}",
        printed.height_m
    );
}

#[test]
fn crouch_jump_matches_table_iii_reference() {
    check(crouch(), 0.6711, 0.6921, 0.675, 33.24);
}

#[test]
fn countermovement_jump_matches_reference() {
    check(cmj(), 0.5414, 0.4431, 0.139, 20.59);
}

#[test]
fn catapult_jump_matches_reference() {
    check(catapult(), 0.7442, 0.7687, 0.979, 36.85);
}

#[test]
fn sea_jump_matches_table_vi_reference() {
    check(sea(), 1.1525, 1.1525, 0.0, 40.17);
}

#[test]
fn crouch_details_match_reference() {
    let jump = Leg::new(&crouch(), Variant::Default).unwrap().simulate();
    assert!(
        (jump.end_time_s - 0.1641).abs() < 0.5e-4,
        "t_lo {}",
        jump.end_time_s
    );
    assert!(
        (jump.end_velocity_mps - 2.798).abs() < 0.0005,
        "v_lo {}",
        jump.end_velocity_mps
    );
    assert!(
        (jump.y_min_m - 0.119).abs() < 0.0005,
        "y_min {}",
        jump.y_min_m
    );
    let f2 = jump.penalties().knee_stop;
    assert!((f2 - 0.9177).abs() < 0.00005, "f2 {f2}");
    assert!(
        (jump.fitness(false) - 0.6159).abs() < 0.00005,
        "fitness {}",
        jump.fitness(false)
    );
    assert!((Robot::PROTOTYPE.knee_stop_height() - 0.11918).abs() < 0.000005);
}

/// The energy quantities of `docs/model.md` ("Energy and power"), `default` variant, no
/// regeneration: (genome, E_elec J, E_cu J), each to ±0.1 %.
#[test]
fn electrical_energy_and_copper_loss_match_the_reference() {
    for (name, genome, elec, copper) in [
        ("crouch", crouch(), 119.44, 68.58),
        ("catapult", catapult(), 116.72, 62.81),
        ("cmj", cmj(), 97.67, 60.73),
        ("sea", sea(), 98.49, 37.02),
    ] {
        let jump = Leg::new(&genome, Variant::Default).unwrap().simulate();
        for (what, actual, expected) in [
            ("E_elec", jump.energy_elec_j, elec),
            ("E_cu", jump.energy_copper_j, copper),
        ] {
            assert!(
                (actual - expected).abs() <= 1e-3 * expected,
                "{name}: {what} {actual} J vs {expected} J"
            );
        }
        // The peak power is drawn in some step.
        assert!(
            jump.power_peak_w > 0.0 && jump.power_peak_w.is_finite(),
            "{name}"
        );
        assert!(
            jump.energy_elec_j <= jump.power_peak_w * jump.end_time_s + 1e-9,
            "{name}"
        );
        // The supply covers the copper loss and the mechanical work.
        assert!(jump.energy_elec_j >= jump.energy_copper_j, "{name}");
    }
}
