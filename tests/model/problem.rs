//! The problem layer: presets, decoding, job-spec validation and its round trip, group keys,
//! and short searches that must reach the presets' known optima.

use evojump::cli::run::run_trials;
use evojump::ga::Optimiser;
use evojump::model::{self, Variant};
use evojump::problem::{JobRequest, JobSpec, Param, Preset, Setting, published};

/// Parses a request from JSON; panics with the serde error if it does not parse.
fn request(json: &str) -> JobRequest {
    serde_json::from_str(json).unwrap_or_else(|e| panic!("{json} does not parse: {e}"))
}

/// Parses and validates (the CLI's missing seed, 1).
fn spec(json: &str) -> JobSpec {
    request(json)
        .validate(1)
        .unwrap_or_else(|e| panic!("{json} is invalid: {e}"))
}

// ---------------------------------------------------------------------------------------
// Presets
// ---------------------------------------------------------------------------------------

/// The preset validates with the expected free genes, slip rule and profile shape.
fn check_preset(name: &str, free: &[&str], enforce_slip: bool, full_current: bool, steps: u8) {
    let spec = spec(&format!(r#"{{"preset":"{name}"}}"#));
    let problem = &spec.problem;
    assert_eq!(problem.free_names(), free, "{name}");
    assert_eq!(problem.bounds().len(), free.len(), "{name}");
    assert_eq!(problem.enforce_slip, enforce_slip, "{name}: enforce_slip");
    assert_eq!(problem.full_current, full_current, "{name}: full_current");
    assert_eq!(
        (problem.hip_steps, problem.knee_steps),
        (steps, steps),
        "{name}"
    );
    assert_eq!(problem.model, Variant::Default, "{name}");
    assert_eq!(
        (
            spec.trials,
            spec.optimiser.generations(),
            spec.optimiser.population()
        ),
        (30, 200, 150),
        "{name}: the paper's sizes"
    );
    assert_eq!(spec.seed, 1);
    assert!(!spec.record_evaluations);
    assert_eq!(
        spec.preset.map(Preset::name),
        Preset::parse(name).map(Preset::name)
    );
    assert_eq!(spec.name, Preset::parse(name).unwrap().name());
}

#[test]
fn every_preset_validates_with_its_free_genes_and_the_paper_defaults() {
    check_preset("crouch", &["y_b0", "i_h0", "i_k0"], false, false, 0);
    check_preset(
        "profile1",
        &["y_b0", "i_h0", "t_h1", "i_h1", "i_k0", "t_k1", "i_k1"],
        false,
        false,
        1,
    );
    let noslip1 = [
        "y_b0", "x_f0", "i_h0", "t_h1", "i_h1", "i_k0", "t_k1", "i_k1",
    ];
    check_preset("profile1-noslip", &noslip1, true, false, 1);
    check_preset("profile-noslip", &noslip1, true, false, 1);
    let mut noslip4 = vec!["y_b0".to_string(), "x_f0".to_string()];
    for motor in ["h", "k"] {
        noslip4.push(format!("i_{motor}0"));
        for j in 1..=4 {
            noslip4.push(format!("t_{motor}{j}"));
            noslip4.push(format!("i_{motor}{j}"));
        }
    }
    let noslip4: Vec<&str> = noslip4.iter().map(String::as_str).collect();
    check_preset("profile4-noslip", &noslip4, true, false, 4);
    check_preset(
        "actuator",
        &["y_b0", "rho", "n_h", "n_k", "K_t", "K_s"],
        false,
        true,
        0,
    );
}

#[test]
fn preset_names_parse_and_print_back() {
    for preset in Preset::ALL {
        assert_eq!(Preset::parse(preset.name()), Some(preset));
        let json = serde_json::to_string(&preset).unwrap();
        assert_eq!(json, format!("\"{}\"", preset.name()));
    }
    assert_eq!(
        Preset::parse("profile-noslip"),
        Some(Preset::Profile1NoSlip)
    );
    assert_eq!(Preset::parse("Crouch"), None);
}

#[test]
fn the_actuator_preset_searches_rho_as_an_integer_gene_over_table_v() {
    let spec = spec(r#"{"preset":"actuator"}"#);
    let bounds = spec.problem.bounds();
    let check = |index: usize, lo: f64, hi: f64, integer: bool| {
        let gene = bounds[index];
        assert_eq!(
            (gene.lo, gene.hi, gene.integer),
            (lo, hi, integer),
            "gene {index}"
        );
    };
    check(1, 0.0, 1.0, true);
    check(2, 5.0, 1000.0, false);
    check(3, 5.0, 1000.0, false);
    check(4, 1.0, 500.0, false);
    check(5, 1.0, 500.0, false);
}

// ---------------------------------------------------------------------------------------
// Decoding
// ---------------------------------------------------------------------------------------

#[test]
fn the_published_catapult_genome_decodes_and_scores_like_the_model() {
    let problem = spec(r#"{"preset":"profile1"}"#).problem;
    // y_b0, i_h0, t_h1, i_h1, i_k0, t_k1, i_k1
    let genome = [0.127, 1.47, 0.099, -7.5, 9.77, 0.103, 12.0];
    let published = published::genome("catapult").unwrap();
    assert_eq!(problem.decode(&genome), published);
    let jump = model::simulate(&published, Variant::Default).unwrap();
    let fitness = problem.fitness(&genome);
    assert!(fitness > 0.3, "the catapult jumps: F = {fitness}");
    assert_eq!(fitness.to_bits(), jump.fitness(false).to_bits());
    let evaluation = problem.evaluate(&genome).unwrap();
    assert_eq!(evaluation.fitness.to_bits(), fitness.to_bits());
    assert_eq!(evaluation.end_reason, "liftoff");
}

#[test]
fn the_published_crouch_and_sea_genomes_decode_from_their_presets() {
    let crouch = spec(r#"{"preset":"crouch"}"#).problem;
    assert_eq!(
        crouch.decode(&[0.119, -7.5, 12.0]),
        published::genome("crouch").unwrap()
    );
    let actuator = spec(r#"{"preset":"actuator"}"#).problem;
    let sea = actuator.decode(&[0.120, 1.0, 77.62, 77.51, 54.54, 54.74]);
    assert_eq!(sea, published::genome("sea").unwrap());
    let sea_fitness = actuator.fitness(&[0.120, 1.0, 77.62, 77.51, 54.54, 54.74]);
    let expected = model::simulate(&sea, Variant::Default)
        .unwrap()
        .fitness(false);
    assert_eq!(sea_fitness.to_bits(), expected.to_bits());
}

#[test]
fn a_genome_the_model_rejects_scores_zero() {
    // y_b0 = 0.2793 with the foot 10 cm to the side: the leg cannot reach the ground.
    let problem = spec(r#"{"preset":"profile1-noslip"}"#).problem;
    let genome = [0.2793, 0.1, 0.0, 0.1, -7.5, 0.0, 0.1, 12.0];
    assert!(problem.evaluate(&genome).is_err());
    assert_eq!(problem.fitness(&genome), 0.0);
}

// ---------------------------------------------------------------------------------------
// Validation
// ---------------------------------------------------------------------------------------

/// The request parses but is rejected on `field` with a message containing `rule`.
fn check_rejected(json: &str, field: &str, rule: &str) {
    match request(json).validate(1) {
        Ok(spec) => panic!("{json} was accepted: {spec:?}"),
        Err(error) => {
            assert_eq!(error.field, field, "{json}: {error}");
            assert!(
                error.message.contains(rule),
                "{json}: message {:?} does not contain {rule:?}",
                error.message
            );
        }
    }
}

/// The request does not even parse; the serde error contains `rule`.
fn check_unparsable(json: &str, rule: &str) {
    match serde_json::from_str::<JobRequest>(json) {
        Ok(request) => panic!("{json} parsed: {request:?}"),
        Err(error) => assert!(
            error.to_string().contains(rule),
            "{json}: {error} does not contain {rule:?}"
        ),
    }
}

/// The request is valid.
fn check_accepted(json: &str) {
    spec(json);
}

#[test]
fn json_that_is_not_a_request_names_the_problem() {
    check_unparsable(r#"{"preset":"crouch","bogus":1}"#, "bogus");
    check_unparsable(r#"{"problem":{"stepz":1}}"#, "stepz");
    check_unparsable(r#"{"ga":{"populaton":10}}"#, "populaton");
    check_unparsable(
        r#"{"problem":{"genes":{"y_b0":{"range":[0.1,0.2],"fixed":0.1}}}}"#,
        "column",
    );
    check_unparsable(
        r#"{"problem":{"genes":{"y_b0":{"between":[0.1,0.2]}}}}"#,
        "between",
    );
    check_unparsable(
        r#"{"problem":{"genes":{"y_b0":{"range":[0.1]}}}}"#,
        "length 2",
    );
    check_unparsable(r#"{"problem":{"model":"printed"}}"#, "printed");
    // JSON has no infinity: 1e999 is out of range for f64, and serde says so.
    check_unparsable(
        r#"{"problem":{"genes":{"y_b0":{"range":[0.1,1e999]}}}}"#,
        "out of range",
    );
    check_unparsable(r#"{"ga":{"p_c1":-1e999}}"#, "out of range");
    check_unparsable(r#"{"seed":-1}"#, "invalid value");
    check_unparsable(r#"{"problem":{"hip_steps":256}}"#, "invalid value");
    check_unparsable(r#"{"ga":{"population":1.5}}"#, "invalid type");
}

#[test]
fn unknown_names_are_rejected_with_the_field() {
    check_rejected(
        r#"{"preset":"crouch","problem":{"genes":{"foo":{"range":[0,1]}}}}"#,
        "problem.genes.foo",
        "unknown gene",
    );
    // crouch has no profile steps, so there is no t_h1.
    check_rejected(
        r#"{"preset":"crouch","problem":{"genes":{"t_h1":{"range":[0.1,0.2]}}}}"#,
        "problem.genes.t_h1",
        "unknown gene",
    );
    check_rejected(
        r#"{"preset":"actuator","problem":{"genes":{"i_h0":{"fixed":1}}}}"#,
        "problem.genes.i_h0",
        "full-current",
    );
    check_rejected(r#"{"preset":"jump"}"#, "preset", "unknown preset");
    check_rejected(r#"{"preset":""}"#, "preset", "unknown preset");
}

#[test]
fn empty_and_inverted_ranges_are_rejected() {
    check_rejected(
        r#"{"problem":{"genes":{"y_b0":{"range":[0.2,0.1]}}}}"#,
        "problem.genes.y_b0",
        "empty or inverted",
    );
    check_rejected(
        r#"{"problem":{"genes":{"y_b0":{"range":[0.15,0.15]}}}}"#,
        "problem.genes.y_b0",
        "empty or inverted",
    );
    check_rejected(
        r#"{"preset":"profile1","problem":{"genes":{"i_k1":{"range":[5,-1]}}}}"#,
        "problem.genes.i_k1",
        "empty or inverted",
    );
}

#[test]
fn ranges_outside_the_physics_are_rejected() {
    let crouch = |genes: &str| format!(r#"{{"preset":"crouch","problem":{{"genes":{genes}}}}}"#);
    let profile1 =
        |genes: &str| format!(r#"{{"preset":"profile1","problem":{{"genes":{genes}}}}}"#);
    let actuator =
        |genes: &str| format!(r#"{{"preset":"actuator","problem":{{"genes":{genes}}}}}"#);
    let cases = [
        // The rigid hip (ρ fixed 0) has a 7.5 A amplifier.
        (
            crouch(r#"{"i_h0":{"range":[-7.6,0]}}"#),
            "problem.genes.i_h0",
            "7.5",
        ),
        (
            crouch(r#"{"i_h0":{"fixed":7.51}}"#),
            "problem.genes.i_h0",
            "7.5",
        ),
        (
            crouch(r#"{"i_k0":{"range":[0,12.5]}}"#),
            "problem.genes.i_k0",
            "12 A",
        ),
        (
            crouch(r#"{"i_k0":{"fixed":-13}}"#),
            "problem.genes.i_k0",
            "12 A",
        ),
        (
            crouch(r#"{"y_b0":{"range":[0.1,0.2794]}}"#),
            "problem.genes.y_b0",
            "0.2794",
        ),
        (
            crouch(r#"{"y_b0":{"range":[0,0.2]}}"#),
            "problem.genes.y_b0",
            "0.2794",
        ),
        (
            crouch(r#"{"y_b0":{"range":[-0.1,0.2]}}"#),
            "problem.genes.y_b0",
            "0.2794",
        ),
        (
            crouch(r#"{"y_b0":{"fixed":0.3}}"#),
            "problem.genes.y_b0",
            "0.2794",
        ),
        (
            crouch(r#"{"x_f0":{"range":[-0.3,0]}}"#),
            "problem.genes.x_f0",
            "foot offset",
        ),
        (
            profile1(r#"{"t_h1":{"range":[0.01,1.6]}}"#),
            "problem.genes.t_h1",
            "1.5",
        ),
        (
            profile1(r#"{"t_k1":{"fixed":-0.1}}"#),
            "problem.genes.t_k1",
            "1.5",
        ),
        (
            profile1(r#"{"t_k":{"range":[0.1,2]}}"#),
            "problem.genes.t_k",
            "1.5",
        ),
        (
            actuator(r#"{"n_h":{"range":[-5,100]}}"#),
            "problem.genes.n_h",
            "gear",
        ),
        (
            actuator(r#"{"n_k":{"fixed":0}}"#),
            "problem.genes.n_k",
            "gear",
        ),
        (
            actuator(r#"{"n_k":{"range":[5,20000]}}"#),
            "problem.genes.n_k",
            "gear",
        ),
        (
            actuator(r#"{"K_s":{"range":[0,10]}}"#),
            "problem.genes.K_s",
            "K_s",
        ),
        (
            actuator(r#"{"K_t":{"range":[0,10]}}"#),
            "problem.genes.K_t",
            "lo > 0",
        ),
        (
            actuator(r#"{"rho":{"range":[0,2]}}"#),
            "problem.genes.rho",
            "[0, 1]",
        ),
        (
            crouch(r#"{"rho":{"fixed":0.5}}"#),
            "problem.genes.rho",
            "rho",
        ),
    ];
    for (json, field, rule) in &cases {
        check_rejected(json, field, rule);
    }
}

#[test]
fn the_ends_of_the_physical_ranges_are_accepted() {
    let crouch = |genes: &str| format!(r#"{{"preset":"crouch","problem":{{"genes":{genes}}}}}"#);
    check_accepted(&crouch(r#"{"i_h0":{"range":[-7.5,7.5]}}"#));
    check_accepted(&crouch(r#"{"i_k0":{"range":[-12,12]}}"#));
    check_accepted(&crouch(r#"{"y_b0":{"range":[0.001,0.2793]}}"#));
    check_accepted(r#"{"preset":"profile1","problem":{"genes":{"t_h1":{"range":[0,1.5]}}}}"#);
    check_accepted(
        r#"{"preset":"actuator","problem":{"genes":{"n_h":{"range":[1,10000]},"K_s":{"fixed":100000}}}}"#,
    );
    // A hip SEA allows the EC 40's 12 A at the hip.
    check_accepted(
        r#"{"problem":{"genes":{"rho":{"fixed":1},"K_t":{"fixed":50},"i_h0":{"range":[-12,2]}}}}"#,
    );
    check_accepted(
        r#"{"problem":{"genes":{"rho":{"range":[0,1]},"K_t":{"range":[1,500]},"i_h0":{"range":[-12,2]}}}}"#,
    );
}

#[test]
fn inconsistent_problems_are_rejected_with_the_field() {
    check_rejected(
        r#"{"preset":"actuator","problem":{"hip_steps":1}}"#,
        "problem.full_current",
        "hip_steps and knee_steps must be 0",
    );
    check_rejected(
        r#"{"problem":{"full_current":true,"knee_steps":2}}"#,
        "problem.full_current",
        "must be 0",
    );
    check_rejected(
        r#"{"problem":{"hip_steps":9}}"#,
        "problem.hip_steps",
        "between 0 and 8",
    );
    check_rejected(
        r#"{"problem":{"genes":{"rho":{"range":[0,1]}}}}"#,
        "problem.genes.K_t",
        "K_t > 0",
    );
    check_rejected(
        r#"{"problem":{"genes":{"rho":{"range":[0,1]},"K_t":{"fixed":0}}}}"#,
        "problem.genes.K_t",
        "K_t > 0",
    );
    check_rejected(
        r#"{"problem":{"genes":{"rho":{"fixed":1}}}}"#,
        "problem.genes.K_t",
        "K_t > 0",
    );
    check_rejected(
        r#"{"preset":"crouch","problem":{"genes":{"y_b0":{"fixed":0.1},"i_h0":{"fixed":-7.5},"i_k0":{"fixed":12}}}}"#,
        "problem.genes",
        "every gene is fixed",
    );
}

#[test]
fn bad_sizes_seeds_and_names_are_rejected_with_the_field() {
    let cases = [
        (
            r#"{"preset":"crouch","ga":{"population":1}}"#,
            "ga.population",
            "between 2 and 10000",
        ),
        (
            r#"{"preset":"crouch","ga":{"population":0}}"#,
            "ga.population",
            "got 0",
        ),
        (
            r#"{"preset":"crouch","ga":{"population":10001}}"#,
            "ga.population",
            "got 10001",
        ),
        (
            r#"{"preset":"crouch","ga":{"generations":0}}"#,
            "ga.generations",
            "between 1 and 10000",
        ),
        (
            r#"{"preset":"crouch","ga":{"generations":10001}}"#,
            "ga.generations",
            "10001",
        ),
        (
            r#"{"preset":"crouch","ga":{"population":10,"elite":10}}"#,
            "ga.elite",
            "smaller",
        ),
        (
            r#"{"preset":"crouch","ga":{"elite":150}}"#,
            "ga.elite",
            "smaller",
        ),
        (
            r#"{"preset":"crouch","ga":{"p_c2":1.5}}"#,
            "ga.p_c2",
            "[0, 1]",
        ),
        (
            r#"{"preset":"crouch","ga":{"p_m1":-0.5}}"#,
            "ga.p_m1",
            "[0, 1]",
        ),
        (
            r#"{"preset":"crouch","ga":{"gamma_min":-1}}"#,
            "ga.gamma_min",
            ">= 0",
        ),
        (
            r#"{"preset":"crouch","ga":{"sigma_scale":0}}"#,
            "ga.sigma_scale",
            "(0, 10]",
        ),
        (
            r#"{"preset":"crouch","trials":0}"#,
            "trials",
            "between 1 and 1000",
        ),
        (r#"{"preset":"crouch","trials":1001}"#, "trials", "got 1001"),
        (
            r#"{"preset":"crouch","seed":9007199254740992}"#,
            "seed",
            "9007199254740991",
        ),
        (
            r#"{"preset":"crouch","seed":18446744073709551615}"#,
            "seed",
            "between 0",
        ),
        (
            r#"{"preset":"crouch","name":""}"#,
            "name",
            "1 to 200 characters",
        ),
        (
            r#"{"preset":"crouch","name":"   "}"#,
            "name",
            "1 to 200 characters",
        ),
        (
            r#"{"preset":"crouch","name":"a\u0007b"}"#,
            "name",
            "control characters",
        ),
    ];
    for (json, field, rule) in cases {
        check_rejected(json, field, rule);
    }
    let long_name = format!(r#"{{"preset":"crouch","name":"{}"}}"#, "x".repeat(201));
    check_rejected(&long_name, "name", "1 to 200 characters");
}

#[test]
fn the_ends_of_the_size_and_seed_ranges_are_accepted() {
    check_accepted(r#"{"preset":"crouch","ga":{"population":2,"elite":1}}"#);
    check_accepted(r#"{"preset":"crouch","ga":{"population":10000,"generations":10000}}"#);
    check_accepted(r#"{"preset":"crouch","ga":{"generations":1}}"#);
    check_accepted(r#"{"preset":"crouch","trials":1}"#);
    check_accepted(r#"{"preset":"crouch","trials":1000}"#);
    check_accepted(r#"{"preset":"crouch","seed":0}"#);
    let spec = spec(r#"{"preset":"crouch","seed":9007199254740991,"name":"  max  "}"#);
    assert_eq!(spec.seed, (1 << 53) - 1);
    assert_eq!(spec.name, "max");
}

#[test]
fn a_missing_seed_takes_the_callers_seed_and_a_given_one_wins() {
    let request = request(r#"{"preset":"crouch"}"#);
    assert_eq!(request.validate(77).unwrap().seed, 77);
    let request = self::request(r#"{"preset":"crouch","seed":5}"#);
    assert_eq!(request.validate(77).unwrap().seed, 5);
}

// ---------------------------------------------------------------------------------------
// Round trip and group keys
// ---------------------------------------------------------------------------------------

/// The explicit request of a spec, through JSON and validated again (with a different
/// fallback seed), is the same spec.
fn check_round_trip(json: &str) {
    let original = spec(json);
    let stored = serde_json::to_string(&original.to_request()).unwrap();
    let reparsed: JobRequest = serde_json::from_str(&stored).unwrap();
    assert_eq!(reparsed, original.to_request(), "{stored}");
    let revalidated = reparsed
        .validate(12345)
        .unwrap_or_else(|e| panic!("{stored} no longer validates: {e}"));
    assert_eq!(revalidated, original, "{json} → {stored}");
    // The stored form is stable: storing it again gives the same text.
    assert_eq!(
        serde_json::to_string(&revalidated.to_request()).unwrap(),
        stored
    );
}

#[test]
fn every_preset_round_trips_through_its_stored_request() {
    for preset in Preset::ALL {
        check_round_trip(&format!(r#"{{"preset":"{}"}}"#, preset.name()));
    }
}

#[test]
fn a_custom_spec_round_trips_through_its_stored_request() {
    check_round_trip(
        r#"{
            "name": "custom knees",
            "problem": {
                "hip_steps": 2,
                "knee_steps": 3,
                "enforce_slip": true,
                "model": "as_printed",
                "genes": {
                    "x_f0": {"range": [-0.05, 0.05]},
                    "i_h": {"range": [-5, 0]},
                    "i_h1": {"fixed": -7.5},
                    "t_k": {"range": [0.02, 0.5]},
                    "rho": {"range": [0, 1]},
                    "K_t": {"range": [10, 300]},
                    "n_k": {"fixed": 120.5}
                }
            },
            "ga": {"population": 40, "generations": 30, "elite": 3, "p_c1": 0.3,
                   "gamma_min": 0.123456789, "sigma_scale": 0.1, "sigma_shrink": 0.7},
            "trials": 7,
            "seed": 9007199254740991,
            "record_evaluations": true
        }"#,
    );
    check_round_trip(r#"{"preset":"profile1","problem":{"genes":{"y_b0":{"fixed":0.127}}}}"#);
}

#[test]
fn a_group_key_sets_every_step_and_a_named_step_overrides_it() {
    let problem = spec(
        r#"{"problem":{"hip_steps":2,"genes":{"i_h":{"range":[-5,0]},"i_h1":{"fixed":-7.5}}}}"#,
    )
    .problem;
    let setting = |param: Param| {
        problem
            .genes
            .iter()
            .find(|gene| gene.param == param)
            .unwrap_or_else(|| panic!("{param:?} missing"))
            .setting
    };
    let group = Setting::Free { lo: -5.0, hi: 0.0 };
    assert_eq!(setting(Param::HipCurrent(0)), group);
    assert_eq!(setting(Param::HipCurrent(1)), Setting::Fixed(-7.5));
    assert_eq!(setting(Param::HipCurrent(2)), group);
    // Untouched genes keep Table II's ranges.
    assert_eq!(
        setting(Param::HipTime(1)),
        Setting::Free { lo: 0.01, hi: 0.75 }
    );
    assert_eq!(
        setting(Param::KneeCurrent(0)),
        Setting::Free { lo: -2.0, hi: 12.0 }
    );
    assert_eq!(
        problem.free_names(),
        ["y_b0", "i_h0", "t_h1", "t_h2", "i_h2", "i_k0"]
    );
    // A genome fills the free genes in that order around the fixed one.
    let decoded = problem.decode(&[0.12, -1.0, 0.2, 0.3, -2.0, 4.0]);
    assert_eq!(decoded.i_h, Some(vec![-1.0, -7.5, -2.0]));
    assert_eq!(decoded.t_h, vec![0.2, 0.3]);
    assert_eq!(decoded.i_k, Some(vec![4.0]));
}

#[test]
fn a_bad_group_key_is_reported_on_the_group() {
    check_rejected(
        r#"{"problem":{"hip_steps":2,"genes":{"i_h":{"range":[-9,0]}}}}"#,
        "problem.genes.i_h",
        "7.5",
    );
    // A bad named step is reported on its own name, even next to a good group value.
    check_rejected(
        r#"{"problem":{"hip_steps":2,"genes":{"i_h0":{"range":[-9,0]},"i_h":{"range":[-5,0]}}}}"#,
        "problem.genes.i_h0",
        "7.5",
    );
}

// ---------------------------------------------------------------------------------------
// Short searches reach the known optima
// ---------------------------------------------------------------------------------------

/// A reduced search of `preset` (4 trials × 60 generations × 60, seed 1) finds at least
/// `fraction` of `optimum`, the best fitness an independent optimiser found for it.
fn check_search(preset: &str, optimum: f64, fraction: f64) {
    let spec = spec(&format!(
        r#"{{"preset":"{preset}","trials":4,"seed":1,"ga":{{"population":60,"generations":60}}}}"#
    ));
    let results = run_trials(&spec, &|_, _| {}).expect("the search runs");
    assert_eq!(results.len(), 4);
    let best = results
        .iter()
        .map(|trial| trial.best_fitness)
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(
        best >= fraction * optimum,
        "{preset}: best {best} < {fraction} × {optimum}; trial bests {:?}",
        results.iter().map(|t| t.best_fitness).collect::<Vec<_>>()
    );
    // Nothing beats the optimum by more than rounding noise of the independent search.
    assert!(
        best <= optimum * 1.01,
        "{preset}: best {best} above the optimum {optimum}"
    );
    for trial in &results {
        assert_eq!(trial.generations.len(), 60);
        let evaluation = trial.best_evaluation.as_ref().expect("the best simulates");
        assert_eq!(evaluation.fitness.to_bits(), trial.best_fitness.to_bits());
    }
}

#[test]
fn a_short_crouch_search_reaches_the_known_optimum() {
    check_search("crouch", 0.6854, 0.98);
}

#[test]
fn a_short_profile1_search_reaches_the_known_optimum() {
    check_search("profile1", 0.744, 0.98);
}

#[test]
fn a_short_actuator_search_reaches_the_known_optimum() {
    check_search("actuator", 1.19, 0.97);
}

#[test]
fn the_ga_on_a_problem_is_the_same_with_and_without_the_cli_runner() {
    // run_trials is a thin executor: trial 2 driven by hand gives the same best.
    let spec =
        spec(r#"{"preset":"crouch","trials":3,"seed":9,"ga":{"population":12,"generations":6}}"#);
    let problem = &spec.problem;
    let ga = Optimiser::new(spec.optimiser, problem.bounds()).unwrap();
    let state = ga.run_trial(
        spec.seed,
        2,
        &|genome: &[f64]| problem.fitness(genome),
        |_, _| {},
    );
    let results = run_trials(&spec, &|_, _| {}).unwrap();
    let best = state.best.unwrap();
    assert_eq!(results[2].trial, 2);
    assert_eq!(results[2].best_fitness.to_bits(), best.fitness.to_bits());
    assert_eq!(results[2].best_generation, best.generation);
    assert_eq!(results[2].best_genome, problem.describe(&best.genome));
}

#[test]
fn batch_evaluation_gives_the_same_trial_as_one_genome_at_a_time() {
    // The problem's batch fitness (vector lanes, both hip kinds mixed in one batch) against
    // the per-genome closure (one scalar jump each): the whole trial state, bit for bit.
    for preset in ["actuator", "profile1-noslip"] {
        let spec = spec(&format!(
            r#"{{"preset":"{preset}","trials":1,"seed":4,"ga":{{"population":40,"generations":8}}}}"#
        ));
        let problem = &spec.problem;
        let ga = Optimiser::new(spec.optimiser, problem.bounds()).unwrap();
        let batch = ga.run_trial(spec.seed, 0, problem, |_, _| {});
        let single = ga.run_trial(
            spec.seed,
            0,
            &|genome: &[f64]| problem.fitness(genome),
            |_, _| {},
        );
        assert_eq!(
            serde_json::to_string(&batch).unwrap(),
            serde_json::to_string(&single).unwrap(),
            "{preset}"
        );
    }
}
