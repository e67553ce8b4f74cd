//! One error shape for every failure: `{"error": {"code", "message", "field"}}`, and the JSON
//! body extractor that puts malformed JSON into it too.

use axum::Json;
use axum::body::Bytes;
use axum::extract::{FromRequest, Request};
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::problem::SpecError;
use crate::store::StoreError;

/// Largest request body, bytes.
pub const BODY_LIMIT: usize = 1024 * 1024;

/// Seconds a shed request is told to wait (`Retry-After` of 503).
pub const RETRY_AFTER_S: u32 = 1;

/// Seconds a refused submission is told to wait (`Retry-After` of 429): jobs end slowly.
pub const JOB_RETRY_AFTER_S: u32 = 30;

/// Every way a request can fail.
#[derive(Debug, thiserror::Error)]
pub enum ApiError {
    /// 400: the body is not JSON at all.
    #[error("{message}")]
    InvalidJson {
        /// What the parser said.
        message: String,
        /// Where, when known.
        field: Option<String>,
    },
    /// 422: well-formed, but breaks a rule (unknown field, wrong type, out of range).
    #[error("{message}")]
    Invalid {
        /// The rule broken.
        message: String,
        /// The field.
        field: Option<String>,
    },
    /// 401: a write without the right bearer token.
    #[error("{0}")]
    Unauthorized(String),
    /// 403: a cross-site write, or a `Host` this server does not answer to.
    #[error("{0}")]
    Forbidden(String),
    /// 415: a body that is not `Content-Type: application/json`.
    #[error("{0}")]
    UnsupportedMediaType(String),
    /// 403: past one of the server's limits (the message names it and its value). A policy
    /// of this server, not a malformed request: the same request is fine on a server with a
    /// higher limit, which is why it is not a 422.
    #[error("{message}")]
    LimitExceeded {
        /// The limit, its value and what was asked.
        message: String,
        /// The field that asked for too much.
        field: String,
    },
    /// 429: too many queued and running jobs; retry later.
    #[error("{0}")]
    TooManyJobs(String),
    /// 503: every slot for this kind of work is taken; retry in a moment.
    #[error("{0}")]
    Overloaded(String),
    /// 404: no such resource.
    #[error("{0}")]
    NotFound(String),
    /// 405: the path exists, the method does not.
    #[error("{0}")]
    MethodNotAllowed(String),
    /// 409: the resource is in the wrong state.
    #[error("{0}")]
    Conflict(String),
    /// 413: body too large.
    #[error("request body is larger than the limit of {0} bytes")]
    PayloadTooLarge(usize),
    /// 500: a storage failure (logged; the client sees only "internal error").
    #[error("storage: {0}")]
    Store(#[from] StoreError),
    /// 500: anything else that is our fault.
    #[error("internal: {0}")]
    Internal(String),
}

#[derive(Serialize, utoipa::ToSchema)]
pub(crate) struct ErrorBody {
    error: ErrorDetail,
}

/// The error object of every non-2xx response.
#[derive(Serialize, utoipa::ToSchema)]
pub(crate) struct ErrorDetail {
    /// Machine-readable code: `invalid_json`, `invalid_request`, `unauthorized`, `forbidden`,
    /// `not_found`, `method_not_allowed`, `conflict`, `payload_too_large`,
    /// `unsupported_media_type`, `limit_exceeded`, `too_many_jobs`, `overloaded`, `internal`.
    code: &'static str,
    /// Human-readable message naming the problem.
    message: String,
    /// The offending field as a dotted path, when there is one.
    field: Option<String>,
}

impl ApiError {
    /// A 422 about `field`.
    pub fn invalid(field: impl Into<String>, message: impl Into<String>) -> ApiError {
        ApiError::Invalid {
            message: message.into(),
            field: Some(field.into()),
        }
    }

    /// The HTTP status of this error.
    pub fn status_code(&self) -> StatusCode {
        match self {
            ApiError::InvalidJson { .. } => StatusCode::BAD_REQUEST,
            ApiError::Invalid { .. } => StatusCode::UNPROCESSABLE_ENTITY,
            ApiError::Unauthorized(_) => StatusCode::UNAUTHORIZED,
            ApiError::Forbidden(_) => StatusCode::FORBIDDEN,
            ApiError::UnsupportedMediaType(_) => StatusCode::UNSUPPORTED_MEDIA_TYPE,
            ApiError::LimitExceeded { .. } => StatusCode::FORBIDDEN,
            ApiError::TooManyJobs(_) => StatusCode::TOO_MANY_REQUESTS,
            ApiError::Overloaded(_) => StatusCode::SERVICE_UNAVAILABLE,
            ApiError::NotFound(_) => StatusCode::NOT_FOUND,
            ApiError::MethodNotAllowed(_) => StatusCode::METHOD_NOT_ALLOWED,
            ApiError::Conflict(_) => StatusCode::CONFLICT,
            ApiError::PayloadTooLarge(_) => StatusCode::PAYLOAD_TOO_LARGE,
            ApiError::Store(_) | ApiError::Internal(_) => StatusCode::INTERNAL_SERVER_ERROR,
        }
    }

    fn code(&self) -> &'static str {
        match self {
            ApiError::InvalidJson { .. } => "invalid_json",
            ApiError::Invalid { .. } => "invalid_request",
            ApiError::Unauthorized(_) => "unauthorized",
            ApiError::Forbidden(_) => "forbidden",
            ApiError::UnsupportedMediaType(_) => "unsupported_media_type",
            ApiError::LimitExceeded { .. } => "limit_exceeded",
            ApiError::TooManyJobs(_) => "too_many_jobs",
            ApiError::Overloaded(_) => "overloaded",
            ApiError::NotFound(_) => "not_found",
            ApiError::MethodNotAllowed(_) => "method_not_allowed",
            ApiError::Conflict(_) => "conflict",
            ApiError::PayloadTooLarge(_) => "payload_too_large",
            ApiError::Store(_) | ApiError::Internal(_) => "internal",
        }
    }
}

impl From<SpecError> for ApiError {
    fn from(error: SpecError) -> Self {
        ApiError::Invalid {
            message: format!("{}: {}", error.field, error.message),
            field: Some(error.field),
        }
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let status = self.status_code();
        let (message, field) = match &self {
            ApiError::Store(_) | ApiError::Internal(_) => {
                // The cause goes to the log under an id the client can quote.
                let request_id = format!("{:016x}", rand::random::<u64>());
                tracing::error!(error = %self, %request_id, "request failed");
                (format!("internal error (request id {request_id})"), None)
            }
            ApiError::InvalidJson { message, field } | ApiError::Invalid { message, field } => {
                (message.clone(), field.clone())
            }
            ApiError::LimitExceeded { message, field } => (message.clone(), Some(field.clone())),
            other => (other.to_string(), None),
        };
        let retry_after = match &self {
            ApiError::TooManyJobs(_) => Some(JOB_RETRY_AFTER_S),
            ApiError::Overloaded(_) => Some(RETRY_AFTER_S),
            _ => None,
        };
        let body = ErrorBody {
            error: ErrorDetail {
                code: self.code(),
                message,
                field,
            },
        };
        let mut response = (status, Json(body)).into_response();
        if let Some(seconds) = retry_after {
            response
                .headers_mut()
                .insert(axum::http::header::RETRY_AFTER, seconds.into());
        }
        response
    }
}

/// A JSON body parsed with the path of any error, so the message names the field. The body
/// must say `Content-Type: application/json` (415 otherwise): a browser sends any other type
/// cross-site without asking first, so accepting it would let any web page write.
#[derive(Debug, Clone)]
pub struct ApiJson<T>(pub T);

impl<S, T> FromRequest<S> for ApiJson<T>
where
    S: Send + Sync,
    T: DeserializeOwned,
{
    type Rejection = ApiError;

    async fn from_request(request: Request, state: &S) -> Result<Self, Self::Rejection> {
        let limit = BODY_LIMIT;
        let content_type = request
            .headers()
            .get(axum::http::header::CONTENT_TYPE)
            .and_then(|v| v.to_str().ok());
        if !content_type.is_some_and(is_json) {
            return Err(ApiError::UnsupportedMediaType(format!(
                "the body must be sent with Content-Type: application/json, got {}",
                content_type.map_or("none".to_string(), |t| format!("{t:?}"))
            )));
        }
        let bytes = Bytes::from_request(request, state)
            .await
            .map_err(|rejection| {
                if rejection.status() == StatusCode::PAYLOAD_TOO_LARGE {
                    ApiError::PayloadTooLarge(limit)
                } else {
                    ApiError::InvalidJson {
                        message: format!("cannot read the request body: {rejection}"),
                        field: None,
                    }
                }
            })?;
        parse_json(&bytes).map(ApiJson)
    }
}

/// Whether a `Content-Type` value is JSON: `application/json`, with parameters or not.
pub fn is_json(content_type: &str) -> bool {
    let essence = content_type.split(';').next().unwrap_or("").trim();
    essence.eq_ignore_ascii_case("application/json")
}

/// Parse JSON bytes: syntax errors are 400, type and rule errors 422, both naming the field.
pub fn parse_json<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, ApiError> {
    crate::json::parse_schema_numbers(bytes).map_err(|error| {
        if error.syntax {
            ApiError::InvalidJson {
                message: error.message,
                field: error.field,
            }
        } else {
            ApiError::Invalid {
                message: error.message,
                field: error.field,
            }
        }
    })
}
