//! A robot through the API: `POST /jobs` and `POST /simulate` take one, `GET /jobs/{id}` shows
//! it with what differs from the prototype, the stored spec repeats it, and bad robots are
//! 422s naming the field.

use axum::http::{Method, StatusCode};
use serde_json::json;

use crate::support::api::Api;

#[tokio::test]
async fn a_job_with_a_robot_shows_it_and_its_spec_repeats_it() {
    let api = Api::new(None).await;
    let request = json!({
        "preset": "crouch", "trials": 2, "seed": 3,
        "ga": {"population": 10, "generations": 3},
        "robot": {"m_b": 6, "l_s": 0.16, "hip_motor": {"eta_b": 0.77}},
    });
    let (status, job) = api.call(Method::POST, "/jobs", Some(request)).await;
    assert_eq!(status, StatusCode::CREATED, "{job}");
    let id = job["id"].as_i64().expect("id");
    let (status, job) = api.call(Method::GET, &format!("/jobs/{id}"), None).await;
    assert_eq!(status, StatusCode::OK);
    let robot = &job["robot"];
    assert_eq!(robot["name"], "custom");
    let changed: Vec<&str> = robot["changed"]
        .as_array()
        .expect("changed")
        .iter()
        .map(|c| c["field"].as_str().expect("field"))
        .collect();
    assert_eq!(changed, ["m_b", "l_s", "hip_motor.eta_b"], "{robot}");
    assert_eq!(robot["changed"][0]["value"], 6.0);
    assert_eq!(robot["changed"][0]["prototype"], 4.019);
    assert_eq!(robot["values"]["l_t"], 0.1397);
    // The stored spec writes every field; resubmitting it makes the same job.
    let spec = job["spec"].clone();
    assert_eq!(spec["robot"]["knee_motor"]["eta_b"], 0.375);
    assert_eq!(spec["robot"]["hip_motor"]["eta_b"], 0.77);
    assert_eq!(spec["robot"]["dt"], 0.0001);
    let (status, again) = api.call(Method::POST, "/jobs", Some(spec.clone())).await;
    assert_eq!(status, StatusCode::CREATED, "{again}");
    assert_eq!(again["spec"], spec);
    // A prototype job says so.
    let (_, plain) = api.call(Method::POST,
        "/jobs",
        Some(json!({"preset": "crouch", "trials": 1, "ga": {"population": 10, "generations": 2}})),
    )
    .await;
    assert_eq!(plain["robot"]["name"], "prototype");
    assert_eq!(plain["robot"]["changed"], json!([]));
}

#[tokio::test]
async fn simulate_takes_the_genomes_robot() {
    let api = Api::new(None).await;
    let crouch = json!({"y_b0": 0.119, "i_h": [-7.5], "i_k": [12.0]});
    let (status, base) = api
        .call(Method::POST, "/simulate", Some(json!({"genome": crouch})))
        .await;
    assert_eq!(status, StatusCode::OK, "{base}");
    let mut heavy = crouch.clone();
    heavy["robot"] = json!({"m_b": 6.0, "l_s": 0.16});
    let (status, reply) = api
        .call(
            Method::POST,
            "/simulate",
            Some(json!({"genome": heavy, "trajectory": true, "stride": 50})),
        )
        .await;
    assert_eq!(status, StatusCode::OK, "{reply}");
    let (h0, h1) = (
        base["evaluation"]["height"].as_f64().expect("height"),
        reply["evaluation"]["height"].as_f64().expect("height"),
    );
    assert!(h1 < h0, "a 6 kg body jumps lower: {h1} vs {h0}");
    let clearance = reply["evaluation"]["foot_clearance"]
        .as_f64()
        .expect("clearance");
    assert!((clearance - (h1 - (0.1397 + 0.16))).abs() < 1e-12);
    assert_eq!(reply["trajectory"]["l_s"], 0.16);
    assert_eq!(reply["trajectory"]["l_t"], 0.1397);
}

#[tokio::test]
async fn bad_robots_are_422_naming_the_field() {
    let api = Api::new(None).await;
    for (body, field) in [
        (
            json!({"preset": "crouch", "robot": {"m_b": -1}}),
            "robot.m_b",
        ),
        (
            json!({"preset": "crouch", "robot": {"hip_motor": {"eta_f": 0}}}),
            "robot.hip_motor.eta_f",
        ),
        (
            json!({"preset": "crouch", "robot": {"mass": 4}}),
            "robot.mass",
        ),
        (
            json!({"preset": "crouch", "robot": {"l_t": 0.1, "l_s": 0.1},
                   "problem": {"genes": {"y_b0": {"range": [0.05, 0.25]}}}}),
            "problem.genes.y_b0",
        ),
    ] {
        let (status, reply) = api.call(Method::POST, "/jobs", Some(body.clone())).await;
        assert!(status.is_client_error(), "{body}: {status} {reply}");
        assert_eq!(reply["error"]["field"], field, "{body}: {reply}");
    }
    let (status, reply) = api
        .call(
            Method::POST,
            "/simulate",
            Some(json!({"genome": {"y_b0": 0.119, "robot": {"dt": 0.5}}})),
        )
        .await;
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{reply}");
    assert_eq!(reply["error"]["field"], "genome.robot.dt", "{reply}");
    // Nothing was stored by the refusals.
    let (_, list) = api.call(Method::GET, "/jobs", None).await;
    assert_eq!(list["total"], 0, "{list}");
}

/// A job whose every genome the model rules out (a rule across the robot and the gene
/// ranges) is well-formed: accepted, with a warning on its view that says why all score 0.
#[tokio::test]
async fn a_job_no_genome_of_which_can_simulate_is_accepted_with_a_warning() {
    let api = Api::new(None).await;
    let body = json!({"preset": "actuator", "trials": 1, "ga": {"generations": 2, "population": 4},
                      "robot": {"knee_motor": {"J": 1e-18}}});
    let (status, reply) = api.call(Method::POST, "/jobs", Some(body)).await;
    assert_eq!(status, StatusCode::CREATED, "{reply}");
    let warnings = reply["warnings"].as_array().expect("warnings");
    assert_eq!(warnings.len(), 1, "{reply}");
    assert!(
        warnings[0]
            .as_str()
            .is_some_and(|w| w.contains("knee SEA is too stiff") && w.contains("scores 0")),
        "{reply}"
    );
    let (status, sound) = api
        .call(
            Method::POST,
            "/jobs",
            Some(json!({"preset": "actuator", "trials": 1})),
        )
        .await;
    assert_eq!(status, StatusCode::CREATED, "{sound}");
    assert_eq!(sound["warnings"], json!([]), "{sound}");
}
