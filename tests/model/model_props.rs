//! Properties of the model over random genomes: across the GA's search ranges (Tables II and V)
//! every jump is well-formed, and arbitrary numbers give `Ok` or `Err`, never a panic.

use evojump::model::params::{C_COLLAPSE, C_EXTENDED, DT, G, L, M_B, T_MAX};
use evojump::model::{
    EndReason, Genome, Jump, Lanes, Leg, Sample, Trajectory, Variant,
    simulate_batch_mechanical_with, simulate_batch_with,
};
use proptest::collection::vec;
use proptest::prelude::*;

use crate::support::numeric::jump_numbers;

/// One motor's profile with 0–4 steps: (currents, time stamps), currents in `lo..=hi` A and
/// stamps in Table II's [0.01, 0.75] s, unsorted.
fn profile(lo: f64, hi: f64) -> impl Strategy<Value = (Vec<f64>, Vec<f64>)> {
    (0usize..=4).prop_flat_map(move |steps| (vec(lo..=hi, steps + 1), vec(0.01..=0.75f64, steps)))
}

fn variant() -> impl Strategy<Value = Variant> {
    prop_oneof![Just(Variant::Default), Just(Variant::AsPrinted)]
}

/// Genomes across Table II (y_b0, currents, stamps) and Table V (ρ, n_h, n_k, K_t, K_s), with
/// the foot under the hip half of the time and otherwise up to 5 cm to either side. Some
/// (y_b0, x_f0) pairs are kinematically invalid; the property checks that exactly those fail.
fn search_space_genome() -> impl Strategy<Value = Genome> {
    (
        (0.01..=0.28f64, prop_oneof![Just(0.0), -0.05..=0.05f64]),
        profile(-7.5, 2.0),
        profile(-2.0, 12.0),
        (0u8..=1, 5.0..=1000.0f64, 5.0..=1000.0f64),
        (1.0..=500.0f64, 1.0..=500.0f64),
    )
        .prop_map(
            |((y_b0, x_f0), (i_h, t_h), (i_k, t_k), (rho, n_h, n_k), (k_t, k_s))| Genome {
                y_b0,
                x_f0,
                i_h: Some(i_h),
                t_h,
                i_k: Some(i_k),
                t_k,
                rho,
                n_h,
                n_k,
                k_t,
                k_s,
                robot: None,
            },
        )
}

/// Every output of a jump is a number, the derived quantities lie in their ranges, and a
/// liftoff is energetically possible. `start` is the sample of t = 0.
fn check_jump(genome: &Genome, start: &Sample, jump: &Jump) -> Result<(), TestCaseError> {
    let fields = jump_numbers(jump);
    prop_assert!(fields.iter().all(|v| !v.is_nan()), "NaN in {jump:?}");
    prop_assert!(
        jump.height_m.is_finite() && jump.height_m >= 0.0,
        "{jump:?}"
    );
    prop_assert!((0.0..=T_MAX).contains(&jump.end_time_s), "{jump:?}");
    prop_assert!(jump.y_min_m <= genome.y_b0, "{jump:?}");
    match jump.end_reason {
        EndReason::Liftoff => prop_assert!(jump.end_time_s >= DT, "{jump:?}"),
        EndReason::Extension => {}
        EndReason::Collapse | EndReason::Timeout => prop_assert_eq!(jump.height_m, 0.0),
    }
    // The body gains m·g·(h − y_b0) ≤ ΔE_body (h counts only upward speed). The joints' net
    // work E goes into the body and the springs, E = ΔE_body + ΔU_springs, so with U ≥ 0 the
    // gain is at most E + U_0, the springs' initial pre-load. Explicit Euler adds its O(Δt)
    // drift, which grows with the energy moved and the stance time (mJ for the presets, see
    // model_physics.rs; 24 mJ in a 0.58 s stance of a K_s = 1 knee). The slack of 5 % of the
    // energy moved plus 0.1 J allows for that and is still far below what an unstable
    // integration (stiff SEA, low gear ratio, outside these ranges) fakes: metres of height.
    //
    // Some rare genomes inside these ranges are stiff enough that explicit Euler at the
    // model's Δt does not conserve energy: about 1 in 20 000 of this strategy's genomes
    // (three runs of 40 000 cases), with stiff springs and large oscillating currents,
    // integrate a net work E that is off by 0.1 J to several hundred J (one had E = −349 J
    // and 2 233 J of copper loss in a 0.8 s stance). The model is explicit Euler by its
    // specification, so for those the bound is the one the integral of the joints' work
    // cannot spoil: the body gains at most the pre-load and what the amplifiers drew
    // (without regeneration the drawn energy is at least the motors' mechanical work, since
    // copper and friction only lose). A faked metre of height (some 40 J) still fails it
    // wherever the motors drew less.
    if jump.end_reason == EndReason::Liftoff {
        let mut preload = 0.5 * start.tau_s * start.tau_s / genome.k_s;
        if genome.rho == 1 {
            preload += 0.5 * start.tau_t * start.tau_t / genome.k_t;
        }
        let gain = M_B * G * (jump.height_m - genome.y_b0);
        let budget = jump.energy_j + preload;
        let slack = 0.05 * (jump.energy_j.abs() + preload) + 0.1;
        let drawn = preload + jump.energy_elec_j + 0.1;
        prop_assert!(
            gain <= budget + slack || gain <= drawn,
            "gain {gain} J > work {} J + pre-load {preload} J, and > pre-load + drawn {} J: \
             {jump:?}",
            jump.energy_j,
            jump.energy_elec_j
        );
    }
    let penalties = jump.penalties();
    for factor in [
        penalties.slip,
        penalties.knee_stop,
        penalties.thigh_max,
        penalties.shank_min,
    ] {
        prop_assert!((0.0..=1.0).contains(&factor), "{penalties:?}");
    }
    for enforce_slip in [false, true] {
        let fitness = jump.fitness(enforce_slip);
        prop_assert!(
            (0.0..=jump.height_m).contains(&fitness),
            "fitness {fitness}, {jump:?}"
        );
        if jump.end_reason != EndReason::Liftoff {
            prop_assert_eq!(fitness, 0.0);
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn every_genome_of_the_search_space_gives_a_well_formed_jump(
        genome in search_space_genome(),
        variant in variant(),
    ) {
        let c = genome.x_f0.hypot(genome.y_b0) / (2.0 * L);
        let kinematically_valid = C_COLLAPSE < c && c < C_EXTENDED;
        match Leg::new(&genome, variant) {
            Ok(leg) => {
                prop_assert!(kinematically_valid, "accepted with c = {c}: {genome:?}");
                // Keeps the samples of t = 0 and of the last step only.
                let mut ends = Trajectory::every(u32::MAX);
                let jump = leg.simulate_with(&mut ends);
                check_jump(&genome, &ends.samples[0], &jump)?;
                prop_assert_eq!(jump, leg.simulate(), "a recorder must not change the jump");
            }
            Err(error) => {
                prop_assert!(!kinematically_valid, "rejected with c = {c}: {error}");
                prop_assert_eq!(error.field, "y_b0");
            }
        }
    }

    #[test]
    fn arbitrary_numbers_give_ok_or_err_and_never_panic(
        y_b0 in wild(0.01..=0.27f64),
        x_f0 in wild(-0.1..=0.1f64),
        (i_h, t_h) in wild_profile(),
        (i_k, t_k) in wild_profile(),
        rho in prop_oneof![4 => 0u8..=1, 1 => any::<u8>()],
        n_h in wild(1e-3..=1e6f64),
        n_k in wild(1e-3..=1e6f64),
        k_t in wild(1e-3..=1e6f64),
        k_s in wild(1e-3..=1e6f64),
        variant in variant(),
    ) {
        let genome = Genome { y_b0, x_f0, i_h, t_h, i_k, t_k, rho, n_h, n_k, k_t, k_s, robot: None };
        if let Ok(leg) = Leg::new(&genome, variant) {
            let jump = leg.simulate();
            prop_assert!(jump.height_m.is_finite() && jump.height_m >= 0.0, "{jump:?}");
            let fitness = jump.fitness(true);
            prop_assert!((0.0..=jump.height_m).contains(&fitness), "{jump:?}");
        }
    }
}

/// Any f64 at all: mostly from `plausible` (so that whole genomes pass validation and run the
/// stance, with extreme but valid values), otherwise any bit pattern or a special value.
fn wild(plausible: impl Strategy<Value = f64>) -> impl Strategy<Value = f64> {
    prop_oneof![
        16 => plausible,
        1 => any::<f64>(),
        1 => prop_oneof![
            Just(f64::NAN),
            Just(f64::INFINITY),
            Just(f64::NEG_INFINITY),
            Just(0.0),
            Just(-0.0),
            Just(f64::MIN_POSITIVE),
            Just(f64::MAX),
            Just(-f64::MAX),
        ],
    ]
}

/// A profile that is mostly well-shaped (one more current than stamps; currents of any size,
/// which the model clips; stamps in the stance window) and otherwise anything, or absent.
fn wild_profile() -> impl Strategy<Value = (Option<Vec<f64>>, Vec<f64>)> {
    prop_oneof![
        8 => (0usize..=4).prop_flat_map(|steps| (
            vec(wild(-1e6..=1e6f64), steps + 1).prop_map(Some),
            vec(wild(0.0..=1.5f64), steps),
        )),
        1 => (proptest::option::of(vec(any::<f64>(), 0..=4)), vec(any::<f64>(), 0..=4)),
        1 => vec(wild(0.0..=1.5f64), 0..=1).prop_map(|times| (None, times)),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// The batch kernel gives every jump's bits exactly as one `Leg::simulate` does, at every
    /// lane width, for batches mixing both hips, both variants, centred and offset feet (the
    /// kernel groups them), and every end reason.
    #[test]
    fn batches_equal_single_jumps_bitwise(
        genomes in vec((search_space_genome(), variant()), 1..40),
    ) {
        let legs: Vec<Leg> = genomes
            .iter()
            .filter_map(|(genome, variant)| Leg::new(genome, *variant).ok())
            .collect();
        let single: Vec<String> = legs.iter().map(|leg| format!("{:?}", leg.simulate())).collect();
        for lanes in [Lanes::Auto, Lanes::Four, Lanes::Scalar] {
            let batch: Vec<String> = simulate_batch_with(&legs, lanes)
                .iter()
                .map(|jump| format!("{jump:?}"))
                .collect();
            prop_assert_eq!(&batch, &single, "lanes {:?}", lanes);
        }
    }

    /// Without the electrical totals (a search that reads none of them), every other field
    /// of every jump is the same bits, at every lane width, and those three are NaN.
    #[test]
    fn mechanical_batches_differ_only_in_the_electrical_totals(
        genomes in vec((search_space_genome(), variant()), 1..40),
    ) {
        let legs: Vec<Leg> = genomes
            .iter()
            .filter_map(|(genome, variant)| Leg::new(genome, *variant).ok())
            .collect();
        let full = simulate_batch_with(&legs, Lanes::Scalar);
        for lanes in [Lanes::Auto, Lanes::Four, Lanes::Scalar] {
            for (jump, full) in simulate_batch_mechanical_with(&legs, lanes).iter().zip(&full) {
                prop_assert!(jump.energy_elec_j.is_nan() && jump.energy_copper_j.is_nan());
                prop_assert!(jump.power_peak_w.is_nan());
                let restored = Jump {
                    energy_elec_j: full.energy_elec_j,
                    energy_copper_j: full.energy_copper_j,
                    power_peak_w: full.power_peak_w,
                    ..*jump
                };
                prop_assert_eq!(format!("{restored:?}"), format!("{full:?}"), "lanes {:?}", lanes);
            }
        }
    }
}
