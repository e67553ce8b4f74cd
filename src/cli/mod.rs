//! The subcommands: `simulate`, `run` and `reproduce` (local, no database), `serve` and
//! `worker`.

mod genome_line;
pub mod reproduce;
pub mod run;
pub mod serve;
pub mod simulate;

use std::path::Path;

use crate::model::{Sample, TRAJECTORY_COLUMNS, trajectory_row};

/// Bad input on the command line: exit code 2 and one line on stderr naming the field.
#[derive(Debug, Clone, PartialEq)]
pub struct UsageError {
    /// The offending field, when one can be named.
    pub field: Option<String>,
    /// The JSONL line, for batch input.
    pub line: Option<usize>,
    /// What is wrong.
    pub message: String,
}

impl UsageError {
    /// An error about `field` (or the input as a whole).
    pub fn field(field: Option<String>, message: String) -> Self {
        UsageError {
            field,
            line: None,
            message,
        }
    }

    /// The same error, located on JSONL line `line` (1-based).
    pub fn at_line(mut self, line: usize) -> Self {
        self.line = Some(line);
        self
    }
}

impl std::fmt::Display for UsageError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if let Some(line) = self.line {
            write!(f, "line {line}: ")?;
        }
        if let Some(field) = &self.field {
            write!(f, "field `{field}`: ")?;
        }
        // One line, whatever serde put in the message.
        write!(f, "{}", self.message.replace('\n', " "))
    }
}

impl std::error::Error for UsageError {}

/// Write a trajectory as CSV with a header row.
pub fn write_trajectory_csv(path: &Path, samples: &[Sample]) -> Result<(), csv::Error> {
    let mut writer = csv::Writer::from_path(path)?;
    writer.write_record(TRAJECTORY_COLUMNS)?;
    for sample in samples {
        writer.write_record(trajectory_row(sample).iter().map(|v| v.to_string()))?;
    }
    writer.flush()?;
    Ok(())
}

/// A xorshift64 stream from `state` (not 0): random test input that is the same on every run.
#[cfg(test)]
fn xorshift(mut state: u64) -> impl FnMut() -> u64 {
    move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    }
}
