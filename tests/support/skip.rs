//! Saying "skipped" when a test cannot run here, instead of passing quietly: one line on
//! stderr (the harness does not capture it), and, when `EVOJUMP_SKIPPED` names a file,
//! the same line appended to it, so `.ci/run` can fail a run in which something it
//! installed (Chromium, PostgreSQL) was skipped after all.

use std::io::Write;

/// Report that `what` was skipped because of `why`; `needs` names what would make it run
/// (`postgres`, `chromium`, `avx512`), the word `.ci/run` looks for.
pub fn skipped(needs: &str, what: &str, why: &str) {
    let line = format!("SKIPPED [{needs}] {what}: {why}");
    let _ = writeln!(std::io::stderr(), "{line}");
    if let Ok(path) = std::env::var("EVOJUMP_SKIPPED")
        && let Ok(mut file) = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
    {
        let _ = writeln!(file, "{line}");
    }
}
