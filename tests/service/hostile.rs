//! Hostile callers, through the real router over a fresh SQLite database: cross-site
//! writes, bodies that are not JSON, a foreign `Host` on a loopback server, and every limit
//! at and just past its bound (each refusal names the limit and its value).

use std::time::Duration;

use axum::body::Body;
use axum::http::{Method, Request, StatusCode, header};
use serde_json::{Value, json};

use evojump::api::{HttpOptions, Limits};

use tower::ServiceExt;

use crate::support::api::{Api, Reply};

fn job(trials: u32, generations: u32, population: u32) -> Value {
    json!({
        "preset": "crouch",
        "trials": trials,
        "ga": {"generations": generations, "population": population},
        "seed": 1,
    })
}

/// `reply` is `status` in the one error shape with `code`, and its message contains every
/// one of `needles`.
fn refused(reply: &Reply, status: u16, code: &str, needles: &[&str]) {
    assert_eq!(reply.status.as_u16(), status, "{}", reply.body);
    assert_eq!(reply.body["error"]["code"], code, "{}", reply.body);
    let message = reply.body["error"]["message"].as_str().expect("message");
    for needle in needles {
        assert!(message.contains(needle), "{needle:?} not in {message:?}");
    }
}

#[tokio::test]
async fn a_body_that_is_not_declared_json_is_415_and_writes_nothing() {
    let api = Api::new(None).await;
    let body = job(1, 2, 4).to_string();
    // What a page's `fetch(…, {mode: "no-cors"})` sends, what a form sends, and no type.
    for headers in [
        vec![("content-type", "text/plain;charset=UTF-8")],
        vec![("content-type", "application/x-www-form-urlencoded")],
        vec![("content-type", "multipart/form-data; boundary=x")],
        vec![],
    ] {
        for uri in ["/jobs", "/simulate"] {
            let reply = api.request(Method::POST, uri, &headers, &body).await;
            refused(&reply, 415, "unsupported_media_type", &["application/json"]);
        }
    }
    let reply = api
        .request(
            Method::POST,
            "/jobs/1/cancel",
            &[("content-type", "text/plain")],
            "x",
        )
        .await;
    refused(&reply, 415, "unsupported_media_type", &["application/json"]);
    assert_eq!(api.job_total().await, 0);
    // The same body declared as JSON (with a charset, too) is accepted.
    let reply = api
        .request(
            Method::POST,
            "/jobs",
            &[("content-type", "application/json; charset=utf-8")],
            &body,
        )
        .await;
    assert_eq!(reply.status, StatusCode::CREATED, "{}", reply.body);
}

#[tokio::test]
async fn cross_site_writes_are_403_and_the_servers_own_origin_may_write() {
    let options = HttpOptions {
        cors_origins: vec!["https://lab.example".into()],
        ..HttpOptions::default()
    };
    let api = Api::with_limits(Limits::default(), options).await;
    let body = job(1, 2, 4).to_string();
    let json_type = ("content-type", "application/json");
    let host = ("host", "localhost:8080");
    for headers in [
        vec![json_type, host, ("sec-fetch-site", "cross-site")],
        vec![json_type, host, ("origin", "https://evil.example")],
        vec![json_type, host, ("origin", "null")],
        vec![json_type, host, ("origin", "http://localhost:9999")],
        vec![json_type, host, ("origin", "https://lab.example.evil")],
    ] {
        let reply = api.request(Method::POST, "/jobs", &headers, &body).await;
        refused(&reply, 403, "forbidden", &[]);
        let reply = api
            .request(Method::POST, "/jobs/1/cancel", &headers, "")
            .await;
        refused(&reply, 403, "forbidden", &[]);
    }
    assert_eq!(api.job_total().await, 0);
    // Reads stay open to any page (CORS decides what the page may see).
    let reply = api
        .request(
            Method::GET,
            "/jobs",
            &[host, ("sec-fetch-site", "cross-site")],
            "",
        )
        .await;
    assert_eq!(reply.status, StatusCode::OK);
    // The server's own page, same-origin fetches, an allowed origin and non-browser clients.
    for headers in [
        vec![
            json_type,
            host,
            ("origin", "http://localhost:8080"),
            ("sec-fetch-site", "same-origin"),
        ],
        vec![
            json_type,
            host,
            ("origin", "https://lab.example"),
            ("sec-fetch-site", "cross-site"),
        ],
        vec![json_type, host],
    ] {
        let reply = api.request(Method::POST, "/jobs", &headers, &body).await;
        assert_eq!(
            reply.status,
            StatusCode::CREATED,
            "{headers:?}: {}",
            reply.body
        );
    }
    assert_eq!(api.job_total().await, 3);
}

#[tokio::test]
async fn on_loopback_a_foreign_host_is_403_and_on_a_public_bind_it_is_not_checked() {
    let api = Api::new(None).await;
    for host in [
        "evil.example",
        "evil.example:8080",
        "localhost.evil.example",
        "10.1.2.3:8080",
    ] {
        let reply = api
            .request(Method::GET, "/healthz", &[("host", host)], "")
            .await;
        refused(&reply, 403, "forbidden", &["loopback", host]);
    }
    for host in ["localhost:8080", "127.0.0.1:8080", "[::1]:8080"] {
        let reply = api
            .request(Method::GET, "/healthz", &[("host", host)], "")
            .await;
        assert_eq!(reply.status, StatusCode::OK, "{host}");
    }
    let public = Api::with_limits(
        Limits::default(),
        HttpOptions {
            loopback_only: false,
            ..HttpOptions::default()
        },
    )
    .await;
    let reply = public
        .request(
            Method::GET,
            "/healthz",
            &[("host", "evojump.example:8080")],
            "",
        )
        .await;
    assert_eq!(reply.status, StatusCode::OK);
}

#[tokio::test]
async fn job_size_limits_accept_their_bound_and_refuse_one_past_it_naming_limit_and_value() {
    let limits = Limits {
        max_evaluations_per_job: 1_000,
        max_recorded_evaluations: 200,
        max_genes: 3,
        max_steps: 1,
        ..Limits::default()
    };
    let api = Api::with_limits(limits, HttpOptions::default()).await;
    // Evaluations: 2 × 5 × 100 = 1000 is the bound.
    let reply = api.post_json("/jobs", &job(2, 5, 100)).await;
    assert_eq!(reply.status, StatusCode::CREATED, "{}", reply.body);
    let reply = api.post_json("/jobs", &job(2, 5, 101)).await;
    refused(
        &reply,
        403,
        "limit_exceeded",
        &["max_evaluations_per_job", "1000", "1010"],
    );
    assert_eq!(reply.body["error"]["field"], "trials");
    // Recorded rows: 2 × 10 × 10 = 200 is the bound.
    let mut recorded = job(2, 10, 10);
    recorded["record_evaluations"] = json!(true);
    assert_eq!(
        api.post_json("/jobs", &recorded).await.status,
        StatusCode::CREATED
    );
    recorded["ga"]["population"] = json!(11);
    let reply = api.post_json("/jobs", &recorded).await;
    refused(
        &reply,
        403,
        "limit_exceeded",
        &["max_recorded_evaluations", "200", "220"],
    );
    assert_eq!(reply.body["error"]["field"], "record_evaluations");
    // Genes: crouch has 3 free genes; one more (x_f0) is past the bound.
    let mut genes = job(1, 2, 4);
    genes["problem"] = json!({"genes": {"x_f0": {"range": [-0.05, 0.05]}}});
    let reply = api.post_json("/jobs", &genes).await;
    refused(&reply, 403, "limit_exceeded", &["max_genes", "= 3", "4"]);
    assert_eq!(reply.body["error"]["field"], "problem.genes");
    // Steps: one step per motor is the bound, two are past it (the steps' genes fixed, so
    // only the steps count).
    let mut steps = job(1, 2, 4);
    steps["preset"] = json!("profile1");
    steps["problem"] = json!({"genes": {"t_h1": {"fixed": 0.1}, "i_h1": {"fixed": 0.0}, "t_k1": {"fixed": 0.1}, "i_k1": {"fixed": 0.0}}});
    let reply = api.post_json("/jobs", &steps).await;
    assert_eq!(reply.status, StatusCode::CREATED, "{}", reply.body);
    steps["problem"]["hip_steps"] = json!(2);
    let reply = api.post_json("/jobs", &steps).await;
    refused(&reply, 403, "limit_exceeded", &["max_steps", "= 1", "2"]);
    assert_eq!(reply.body["error"]["field"], "problem.hip_steps");
    assert_eq!(api.job_total().await, 3);
}

#[tokio::test]
async fn a_full_queue_answers_429_with_retry_after_until_a_job_ends() {
    let limits = Limits {
        max_active_jobs: 2,
        ..Limits::default()
    };
    let api = Api::with_limits(limits, HttpOptions::default()).await;
    for _ in 0..2 {
        assert_eq!(
            api.post_json("/jobs", &job(1, 2, 4)).await.status,
            StatusCode::CREATED
        );
    }
    let reply = api.post_json("/jobs", &job(1, 2, 4)).await;
    refused(&reply, 429, "too_many_jobs", &["max_active_jobs", "2"]);
    let retry: u64 = reply.headers[header::RETRY_AFTER]
        .to_str()
        .expect("ASCII")
        .parse()
        .expect("seconds");
    assert!(retry >= 1);
    // A full queue answers before the rules across fields are read (lo ≥ hi here): the
    // door is shut whatever the request says.
    let mut inverted = job(1, 2, 4);
    inverted["problem"] = json!({"genes": {"y_b0": {"range": [0.2, 0.1]}}});
    let reply = api.post_json("/jobs", &inverted).await;
    refused(&reply, 429, "too_many_jobs", &["max_active_jobs"]);
    assert_eq!(api.job_total().await, 2);
    // Once the jobs are done, there is room again.
    api.run_all().await;
    let reply = api.post_json("/jobs", &inverted).await;
    refused(&reply, 422, "invalid_request", &["lo < hi"]);
    assert_eq!(
        api.post_json("/jobs", &job(1, 2, 4)).await.status,
        StatusCode::CREATED
    );
}

#[tokio::test]
async fn compare_ids_and_trajectory_samples_are_limited_at_their_bounds() {
    let limits = Limits {
        max_compare_jobs: 2,
        max_trajectory_samples: 1_502,
        ..Limits::default()
    };
    let api = Api::with_limits(limits, HttpOptions::default()).await;
    for _ in 0..3 {
        api.post_json("/jobs", &job(1, 2, 4)).await;
    }
    api.run_all().await;
    let reply = api.request(Method::GET, "/compare?jobs=1,2", &[], "").await;
    assert_eq!(reply.status, StatusCode::OK, "{}", reply.body);
    let reply = api
        .request(Method::GET, "/compare?jobs=1,2,3", &[], "")
        .await;
    refused(
        &reply,
        403,
        "limit_exceeded",
        &["max_compare_jobs", "= 2", "3"],
    );
    assert_eq!(reply.body["error"]["field"], "jobs");
    // 15 000 steps at stride 10 are at most 1502 samples: the bound; stride 9 is past it.
    let reply = api
        .request(Method::GET, "/jobs/1/best/trajectory?stride=10", &[], "")
        .await;
    assert_eq!(reply.status, StatusCode::OK, "{}", reply.body);
    for uri in [
        "/jobs/1/best/trajectory?stride=9",
        "/jobs/1/trials/0/trajectory?stride=9",
    ] {
        let reply = api.request(Method::GET, uri, &[], "").await;
        refused(
            &reply,
            403,
            "limit_exceeded",
            &["max_trajectory_samples", "1502", "1668"],
        );
        assert_eq!(reply.body["error"]["field"], "stride");
    }
    let genome = json!({"genome": {"y_b0": 0.119, "i_h": [-7.5], "i_k": [12.0]}, "trajectory": true, "stride": 9});
    let reply = api.post_json("/simulate", &genome).await;
    refused(&reply, 403, "limit_exceeded", &["max_trajectory_samples"]);
}

#[tokio::test]
async fn with_every_download_slot_taken_a_download_is_shed_with_503_and_retry_after() {
    let limits = Limits {
        max_concurrent_downloads: 1,
        ..Limits::default()
    };
    let api = Api::with_limits(limits, HttpOptions::default()).await;
    // Enough rows for more pages than the download channel holds (2 pages of 2000).
    let mut long = job(1, 7_000, 2);
    long["ga"]["elite"] = json!(1);
    let reply = api.post_json("/jobs", &long).await;
    assert_eq!(reply.status, StatusCode::CREATED, "{}", reply.body);
    api.run_all().await;
    let request = Request::get("/jobs/1/generations.csv")
        .body(Body::empty())
        .expect("request");
    // This download is not read: it holds its slot.
    let held = api.router.clone().oneshot(request).await.expect("response");
    assert_eq!(held.status(), StatusCode::OK);
    for uri in ["/jobs/1/generations.csv", "/compare?jobs=1"] {
        let reply = api.request(Method::GET, uri, &[], "").await;
        refused(
            &reply,
            503,
            "overloaded",
            &["max_concurrent_downloads", "1"],
        );
        assert_eq!(reply.headers[header::RETRY_AFTER], "1");
    }
    // Reading it to the end frees the slot; the CSV has every row once.
    let bytes = axum::body::to_bytes(held.into_body(), usize::MAX)
        .await
        .expect("body");
    let text = String::from_utf8(bytes.to_vec()).expect("UTF-8");
    assert_eq!(text.lines().count(), 1 + 7_000);
    let mut reply = api.request(Method::GET, "/compare?jobs=1", &[], "").await;
    for _ in 0..100 {
        if reply.status == StatusCode::OK {
            break;
        }
        // The download task ends just after its last page was taken.
        tokio::time::sleep(Duration::from_millis(10)).await;
        reply = api.request(Method::GET, "/compare?jobs=1", &[], "").await;
    }
    assert_eq!(reply.status, StatusCode::OK, "{}", reply.body);
}
