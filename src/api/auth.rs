//! Bearer auth: every write needs the server's token when it has one.

use axum::extract::{Request, State};
use axum::http::{Method, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use subtle::ConstantTimeEq;

use super::error::ApiError;
use super::state::AppState;

/// Writes (every method but GET/HEAD/OPTIONS) need the bearer token when one is set.
pub(in crate::api) async fn require_token(
    State(state): State<AppState>,
    request: Request,
    next: Next,
) -> Response {
    let is_read = matches!(
        *request.method(),
        Method::GET | Method::HEAD | Method::OPTIONS
    );
    if let (false, Some(token)) = (is_read, &state.token) {
        let presented = request
            .headers()
            .get(header::AUTHORIZATION)
            .and_then(|v| v.to_str().ok())
            .and_then(|v| v.strip_prefix("Bearer "))
            .unwrap_or("");
        let matches: bool = presented.as_bytes().ct_eq(token.as_bytes()).into();
        if !matches {
            let message = if presented.is_empty() {
                "this server needs Authorization: Bearer <token> for writes"
            } else {
                "the bearer token is wrong"
            };
            return ApiError::Unauthorized(message.to_string()).into_response();
        }
    }
    next.run(request).await
}
