//! The dashboard: static assets embedded in the binary, served at `/`. It uses only the
//! public API from the browser.

use axum::Router;

use super::AppState;

/// Routes of the dashboard's pages and assets.
pub fn routes() -> Router<AppState> {
    Router::new()
}
