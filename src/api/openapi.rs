//! The OpenAPI document: the operations, each one's error statuses from one table, the
//! bearer scheme, and the document as a server with or without a token serves it.

use utoipa::OpenApi;

use super::{handlers, wire};

/// The OpenAPI document of this API.
#[derive(OpenApi)]
#[openapi(
    info(title = "evojump", description = "Evolve the highest jump of a two-link leg with series-elastic actuators: submit GA jobs, follow their trials, compare them."),
    paths(
        handlers::create_job, handlers::list_jobs, handlers::get_job, handlers::get_best,
        handlers::get_pareto, handlers::get_pareto_trajectory, handlers::get_best_trajectory, handlers::list_trials, handlers::get_trial,
        handlers::get_trial_trajectory, handlers::generations_csv, handlers::cancel_job,
        handlers::compare, handlers::simulate, handlers::healthz, handlers::metrics
    ),
    modifiers(&BearerAuth, &ErrorResponses)
)]
pub struct ApiDoc;

/// Adds to every operation each error status it can answer, with the error schema (and
/// `Retry-After` on 429 and 503), from one table rather than one list per handler.
struct ErrorResponses;

/// The error statuses of `method path`, beyond what the handler's own annotation lists.
fn error_statuses(method: &str, path: &str) -> &'static [u16] {
    match (method, path) {
        ("post", "/jobs") => &[400, 401, 403, 413, 415, 422, 429, 500],
        ("post", "/simulate") => &[400, 401, 403, 413, 415, 422, 500, 503],
        ("post", _) => &[401, 403, 404, 409, 415, 500],
        ("get", "/jobs") => &[403, 422, 500],
        ("get", "/compare") => &[403, 404, 422, 500, 503],
        ("get", "/healthz" | "/metrics") => &[403, 500],
        ("get", p) if p.ends_with("/trajectory") => &[403, 404, 422, 500, 503],
        ("get", "/jobs/{id}/trials/{trial}") => &[403, 404, 422, 500, 503],
        ("get", "/jobs/{id}/best") => &[403, 404, 422, 500, 503],
        ("get", "/jobs/{id}/pareto") => &[403, 404, 409, 422, 500, 503],
        ("get", "/jobs/{id}/generations.csv") => &[403, 404, 500, 503],
        _ => &[403, 404, 500],
    }
}

fn error_description(status: u16) -> &'static str {
    match status {
        400 => "The body is not JSON.",
        401 => "A write without the right bearer token (when the server has one).",
        403 => {
            "A cross-site write (Origin or Sec-Fetch-Site; `forbidden`), a Host that is not a loopback name on a loopback server (`forbidden`), or past one of the server's limits (`limit_exceeded`: `error.field` names the field that asked too much, the message the limit, its value and what was asked)."
        }
        404 => "No such job, trial or result.",
        409 => "The job already ended.",
        413 => "The body is larger than 1 MiB.",
        415 => "The body is not Content-Type: application/json.",
        422 => {
            "Breaks a rule of the request schema; `error.field` names the field, the message the rule and the value."
        }
        429 => "max_active_jobs jobs are queued or running; retry after Retry-After seconds.",
        500 => "Internal error (the message has a request id; the cause is logged).",
        503 => {
            "Every slot for this kind of work is taken (max_concurrent_simulations or max_concurrent_downloads); retry after Retry-After seconds."
        }
        _ => "Error.",
    }
}

impl utoipa::Modify for ErrorResponses {
    fn modify(&self, openapi: &mut utoipa::openapi::OpenApi) {
        use utoipa::openapi::{
            ContentBuilder, Ref, ResponseBuilder, header::HeaderBuilder, schema::Type,
        };
        for (path, item) in openapi.paths.paths.iter_mut() {
            for (method, operation) in [("get", &mut item.get), ("post", &mut item.post)] {
                let Some(operation) = operation.as_mut() else {
                    continue;
                };
                for &status in error_statuses(method, path) {
                    let mut response = ResponseBuilder::new()
                        .description(error_description(status))
                        .content(
                            "application/json",
                            ContentBuilder::new()
                                .schema(Some(Ref::from_schema_name("ErrorBody")))
                                .build(),
                        );
                    if matches!(status, 429 | 503) {
                        response = response.header(
                            "Retry-After",
                            HeaderBuilder::new()
                                .schema(
                                    utoipa::openapi::ObjectBuilder::new()
                                        .schema_type(Type::Integer)
                                        .minimum(Some(1)),
                                )
                                .description(Some("Seconds to wait before retrying."))
                                .build(),
                        );
                    }
                    operation
                        .responses
                        .responses
                        .insert(status.to_string(), response.build().into());
                }
            }
        }
    }
}

struct BearerAuth;

impl utoipa::Modify for BearerAuth {
    fn modify(&self, openapi: &mut utoipa::openapi::OpenApi) {
        use utoipa::openapi::security::{HttpAuthScheme, HttpBuilder, SecurityScheme};
        let components = openapi.components.get_or_insert_with(Default::default);
        components.add_security_scheme(
            "bearer",
            SecurityScheme::Http(HttpBuilder::new().scheme(HttpAuthScheme::Bearer).build()),
        );
    }
}

/// The OpenAPI document as pretty JSON, as a server with a write token serves it (what
/// `openapi/openapi.json` holds): every write names the bearer scheme.
pub fn openapi_json() -> String {
    openapi_json_for(true)
}

/// The OpenAPI document a server serves: with a write token, every write requires the
/// bearer scheme; without one (a loopback server, or `--allow-anonymous-writes`), no
/// operation requires it, so the document states what the server enforces.
pub fn openapi_json_for(token_required: bool) -> String {
    let mut doc = ApiDoc::openapi();
    // The gene classes the hand-written `Genes` schema refers to.
    if let Some(components) = doc.components.as_mut() {
        components.schemas.extend(wire::GenesDoc::components());
    }
    if !token_required {
        for item in doc.paths.paths.values_mut() {
            for operation in [&mut item.get, &mut item.post].into_iter().flatten() {
                operation.security = None;
                operation.responses.responses.remove("401");
            }
        }
        if let Some(description) = doc.info.description.as_mut() {
            description.push_str(
                "\n\nThis server has no write token: writes need no Authorization header.",
            );
        }
    }
    let mut text = doc
        .to_pretty_json()
        .unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"));
    text.push('\n');
    text
}
