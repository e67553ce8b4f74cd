//! The binary as a user runs it: `evojump simulate` and `run` on the command line, `serve`'s
//! flags, `serve` and `worker` processes killed mid-job, and the dashboard in headless
//! Chromium. Every test here spawns `evojump` processes.

#[path = "../support/mod.rs"]
mod support;

mod cli;
mod dashboard;
mod serve_flags;
mod service;
