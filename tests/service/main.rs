//! The service in process: the HTTP API through the real router (`tower::ServiceExt::oneshot`)
//! over a fresh database per test, the store contract on every backend this run can reach, and
//! the worker driven by hand or with injected faults. No process is spawned here.

#[path = "../support/mod.rs"]
mod support;

mod api;
mod api_robot;
mod hostile;
mod pareto;
mod store;
mod worker;
