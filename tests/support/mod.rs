//! What the test crates share: one in-process API harness, one harness for `evojump`
//! processes, one DevTools client for the dashboard, fresh databases, and the "SKIPPED"
//! reporter. Each crate (`tests/model`, `tests/service`, `tests/process`) uses a part of it,
//! hence the `dead_code` allowance.
#![allow(dead_code)]

pub mod api;
pub mod db;
pub mod devtools;
pub mod numeric;
pub mod process;
pub mod skip;
