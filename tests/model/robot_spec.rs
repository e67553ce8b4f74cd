//! A job's robot: the spec's `"robot"`, validated with the field named, the default gene
//! ranges following it, and the stored spec writing it out in full.

use evojump::model::{Motor, Robot};
use evojump::problem::{JobRequest, Setting};

fn request(json: &str) -> JobRequest {
    evojump::json::parse(json.as_bytes()).unwrap_or_else(|e| panic!("{json}: {e}"))
}

fn range(spec: &evojump::problem::JobSpec, name: &str) -> Setting {
    spec.problem
        .genes
        .iter()
        .find(|g| g.param.name() == name)
        .unwrap_or_else(|| panic!("no gene {name}"))
        .setting
}

fn error(json: &str) -> (String, String) {
    let e = request(json).validate(1).expect_err(json);
    (e.field, e.message)
}

#[test]
fn the_prototype_is_the_default_and_its_ranges_are_table_ii() {
    let spec = request(r#"{"preset": "profile1"}"#).validate(1).unwrap();
    assert_eq!(spec.problem.robot, Robot::PROTOTYPE);
    assert_eq!(
        range(&spec, "y_b0"),
        Setting::Free {
            lo: 0.01,
            hi: 0.2793
        }
    );
    assert_eq!(range(&spec, "i_h0"), Setting::Free { lo: -7.5, hi: 2.0 });
    assert_eq!(range(&spec, "i_k1"), Setting::Free { lo: -2.0, hi: 12.0 });
    assert_eq!(range(&spec, "t_h1"), Setting::Free { lo: 0.01, hi: 0.75 });
    // An empty robot object is the prototype too.
    let empty = request(r#"{"preset": "profile1", "robot": {}}"#)
        .validate(1)
        .unwrap();
    assert_eq!(empty, spec);
}

#[test]
fn default_ranges_follow_the_robot() {
    let spec = request(
        r#"{"preset": "profile1", "robot": {"l_t": 0.15, "l_s": 0.17,
            "hip_motor": {"I_max": 5}, "knee_motor": {"I_max": 18}, "t_max": 0.5}}"#,
    )
    .validate(1)
    .unwrap();
    // Up to the highest 0.1 mm below full extension (0.32·(1 − 10⁻⁴) = 0.319968 m).
    assert_eq!(
        range(&spec, "y_b0"),
        Setting::Free {
            lo: 0.0204,
            hi: 0.3199
        }
    );
    assert_eq!(
        range(&spec, "i_h0"),
        Setting::Free {
            lo: -5.0,
            hi: 2.0 * 5.0 / 7.5
        }
    );
    assert_eq!(range(&spec, "i_k0"), Setting::Free { lo: -3.0, hi: 18.0 });
    assert_eq!(range(&spec, "t_k1"), Setting::Free { lo: 0.01, hi: 0.5 });
}

#[test]
fn the_stored_spec_writes_the_whole_robot_and_repeats_the_job() {
    let spec =
        request(r#"{"preset": "crouch", "robot": {"m_b": 6, "l_s": 0.16, "hip_motor": "EC40"}}"#)
            .validate(1)
            .unwrap();
    assert_eq!(spec.problem.robot.m_b, 6.0);
    assert_eq!(spec.problem.robot.hip_motor, Motor::EC40);
    let stored = serde_json::to_value(spec.to_request()).unwrap();
    let robot = &stored["robot"];
    for key in [
        "m_b",
        "l_t",
        "l_s",
        "V_max",
        "mu",
        "psi_min",
        "theta_max",
        "theta_min",
        "dt",
        "t_max",
    ] {
        assert!(robot[key].is_number(), "stored robot lacks {key}: {robot}");
    }
    for motor in ["knee_motor", "hip_motor", "hip_sea_motor"] {
        for key in ["J", "B", "eta_f", "eta_b", "K", "R", "I_max"] {
            assert!(
                robot[motor][key].is_number(),
                "stored {motor} lacks {key}: {robot}"
            );
        }
    }
    let again = request(&stored.to_string()).validate(99).unwrap();
    assert_eq!(again, spec);
    assert!(spec.summary().contains("m_b = 6"), "{}", spec.summary());
}

#[test]
fn an_old_stored_spec_without_a_robot_is_the_prototype() {
    let spec = request(r#"{"preset": "actuator", "trials": 2, "seed": 5}"#)
        .validate(1)
        .unwrap();
    assert_eq!(spec.problem.robot, Robot::PROTOTYPE);
}

#[test]
fn bad_robots_in_a_spec_name_the_field() {
    for (json, field, words) in [
        (
            r#"{"preset": "crouch", "robot": {"m_b": 0}}"#,
            "robot.m_b",
            "greater than 0",
        ),
        (
            r#"{"preset": "crouch", "robot": {"hip_motor": {"eta_b": 1.5}}}"#,
            "robot.hip_motor.eta_b",
            "(0, 1]",
        ),
        (
            r#"{"preset": "crouch", "robot": {"dt": 0.002}}"#,
            "robot.dt",
            "[0.000001, 0.001]",
        ),
        // Gene ranges the robot makes impossible.
        (
            r#"{"preset": "crouch", "robot": {"l_t": 0.1, "l_s": 0.1}, "problem": {"genes": {"y_b0": {"range": [0.05, 0.25]}}}}"#,
            "problem.genes.y_b0",
            "l_t + l_s = 0.2",
        ),
        (
            r#"{"preset": "crouch", "robot": {"hip_motor": {"I_max": 5}}, "problem": {"genes": {"i_h0": {"range": [-7.5, 0]}}}}"#,
            "problem.genes.i_h0",
            "I_max = 5 A",
        ),
        (
            r#"{"preset": "crouch", "robot": {"knee_motor": "EC32"}, "problem": {"genes": {"i_k0": {"fixed": 12}}}}"#,
            "problem.genes.i_k0",
            "I_max = 7.5 A",
        ),
        (
            r#"{"preset": "profile1", "robot": {"t_max": 0.5}, "problem": {"genes": {"t_h1": {"range": [0.1, 0.7]}}}}"#,
            "problem.genes.t_h1",
            "t_max = 0.5",
        ),
    ] {
        let (got, message) = error(json);
        assert_eq!(got, field, "{json}: {message}");
        assert!(
            message.contains(words),
            "{json}: {message:?} should say {words:?}"
        );
    }
    // An SEA no genome can simulate at Δt is well-formed (the rule is across the robot and
    // two ranges): the problem parses, and its warnings say why every genome scores 0.
    let stiff = request(
        r#"{"preset": "actuator", "robot": {"dt": 0.001}, "problem": {"genes": {"K_s": {"range": [300, 500]}, "n_k": {"range": [5, 8]}}}}"#,
    )
    .validate(1)
    .expect("well-formed");
    let warnings = stiff.problem.warnings();
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    assert!(
        warnings[0].starts_with("problem.genes.K_s: the knee SEA is too stiff for robot.dt"),
        "{warnings:?}"
    );
    let sound = request(r#"{"preset": "actuator"}"#)
        .validate(1)
        .expect("sound");
    assert!(sound.problem.warnings().is_empty());
    // Unknown robot fields and motors are refused at parse time, naming the field.
    for (json, field) in [
        (
            r#"{"preset": "crouch", "robot": {"mass": 4}}"#,
            "robot.mass",
        ),
        (
            r#"{"preset": "crouch", "robot": {"knee_motor": "EC45"}}"#,
            "robot.knee_motor",
        ),
        (
            r#"{"preset": "crouch", "robot": {"knee_motor": {"J": 1e-6, "L": 1}}}"#,
            "robot.knee_motor.L",
        ),
        (r#"{"preset": "crouch", "robot": [4]}"#, "robot"),
    ] {
        let e = evojump::json::parse::<JobRequest>(json.as_bytes()).expect_err(json);
        assert_eq!(e.field.as_deref(), Some(field), "{json}: {}", e.message);
    }
}
