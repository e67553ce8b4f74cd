//! HTTP: axum routes, the error shape, auth, OpenAPI and the dashboard's assets. The only
//! module that knows HTTP; it talks to storage and the problem layer, never to workers: a
//! submission only notifies [`AppState::submitted`], and `/metrics` encodes the collector
//! the process hands it ([`AppState::with_metrics`]).
//!
//! The files: `state` (what the handlers share) and `cache` (the caches in it), `router`
//! (routes and layers), `auth` and `guard` (the middleware), `handlers/` (one file per
//! resource), `query` (typed query strings), `compare` (the comparison's statistics),
//! `metrics` (the Prometheus encoding), `openapi`, and the wire and view types.

mod auth;
mod cache;
mod compare;
mod dashboard;
pub mod error;
mod guard;
mod handlers;
pub mod limits;
pub mod metrics;
mod openapi;
mod query;
mod robot;
mod router;
mod state;
pub mod views;
pub mod wire;

pub use error::BODY_LIMIT;
pub use limits::Limits;
pub use openapi::{ApiDoc, openapi_json, openapi_json_for};
pub use router::{HttpOptions, app, app_with};
pub use state::AppState;
