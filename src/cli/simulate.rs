//! `evojump simulate`: one genome (or a JSONL batch) → the jump as JSON.

use std::io::{BufWriter, Read, Write};

use rayon::prelude::*;

use super::UsageError;
use crate::config::SimulateArgs;
use crate::model::{self, Genome, Leg, Robot, RobotInput, Trajectory, Variant};
use crate::problem::{Evaluation, published};

/// Parse one genome from JSON; the error names the field.
pub fn parse_genome(text: &str) -> Result<Genome, UsageError> {
    crate::json::parse(text.as_bytes())
        .map_err(|e| UsageError::field(e.field, format!("invalid genome JSON: {}", e.message)))
}

/// Read a robot argument (inline JSON, `@file` or `-`) as written; errors name `robot.…`.
pub fn parse_robot_input(value: &str) -> Result<RobotInput, UsageError> {
    let text = read_argument(value)?;
    crate::json::parse(text.as_bytes()).map_err(|e| {
        let field = match e.field {
            Some(field) => format!("robot.{field}"),
            None => "robot".into(),
        };
        UsageError::field(Some(field), format!("invalid robot JSON: {}", e.message))
    })
}

/// [`parse_robot_input`], resolved over the prototype.
pub fn parse_robot(value: &str) -> Result<Robot, UsageError> {
    parse_robot_input(value)?
        .resolve("robot.")
        .map_err(|e| UsageError::field(Some(e.field), format!("invalid robot: {}", e.message)))
}

/// `evojump robot`: the prototype, every field, as pretty JSON.
pub fn print_robot() -> Result<(), UsageError> {
    let text = serde_json::to_string_pretty(&Robot::PROTOTYPE)
        .map_err(|e| UsageError::field(None, format!("cannot write the robot: {e}")))?;
    println!("{text}");
    Ok(())
}

pub(crate) fn read_argument(value: &str) -> Result<String, UsageError> {
    if value == "-" {
        let mut text = String::new();
        std::io::stdin()
            .read_to_string(&mut text)
            .map_err(|e| UsageError::field(None, format!("cannot read stdin: {e}")))?;
        Ok(text)
    } else if let Some(path) = value.strip_prefix('@') {
        std::fs::read_to_string(path)
            .map_err(|e| UsageError::field(None, format!("cannot read {path}: {e}")))
    } else {
        Ok(value.to_string())
    }
}

/// The genome's leg on its own robot, or on `robot` when it has none.
fn leg(genome: &Genome, variant: Variant, robot: &Robot) -> Result<Leg, UsageError> {
    let built = match genome.robot {
        Some(_) => Leg::new(genome, variant),
        None => Leg::with_robot(genome, variant, robot),
    };
    built.map_err(|e| {
        UsageError::field(
            Some(e.field.clone()),
            format!("invalid genome: {}", e.message),
        )
    })
}

/// Run the subcommand; a `UsageError` becomes exit code 2.
pub fn run(args: &SimulateArgs) -> Result<(), UsageError> {
    let robot = match &args.robot {
        Some(value) => parse_robot(value)?,
        None => Robot::PROTOTYPE,
    };
    if let Some(path) = &args.genomes {
        if args.trajectory.is_some() {
            return Err(UsageError::field(
                Some("trajectory".into()),
                "--trajectory needs a single genome (--genome or --preset)".into(),
            ));
        }
        return run_batch(path, args, &robot);
    }
    let genome = match (&args.genome, &args.preset) {
        (Some(value), _) => parse_genome(&read_argument(value)?)?,
        (None, Some(name)) => published::genome(name).ok_or_else(|| {
            UsageError::field(
                Some("preset".into()),
                format!(
                    "unknown preset {name:?}: expected one of {}",
                    published::NAMES.join(", ")
                ),
            )
        })?,
        (None, None) => unreachable!("clap requires one input"),
    };
    let leg = leg(&genome, args.model, &robot)?;
    let jump = match &args.trajectory {
        None => leg.simulate(),
        Some(path) => {
            let mut trajectory = Trajectory::every(args.stride);
            let jump = leg.simulate_with(&mut trajectory);
            super::write_trajectory_csv(path, &trajectory.samples).map_err(|e| {
                UsageError::field(
                    Some("trajectory".into()),
                    format!("cannot write {}: {e}", path.display()),
                )
            })?;
            jump
        }
    };
    print_json_line(&Evaluation::of(&jump, args.enforce_slip))
}

fn run_batch(path: &str, args: &SimulateArgs, robot: &Robot) -> Result<(), UsageError> {
    let text = if path == "-" {
        read_argument("-")?
    } else {
        read_argument(&format!("@{path}"))?
    };
    // Validate every line first: bad input prints nothing on stdout.
    let mut legs = Vec::new();
    for (index, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let at_line = |e: UsageError| e.at_line(index + 1);
        let genome = parse_genome(line).map_err(at_line)?;
        legs.push(leg(&genome, args.model, robot).map_err(at_line)?);
    }
    // Chunks in parallel, each through the batch kernel (vector lanes); order is kept.
    let results: Vec<Evaluation> = legs
        .par_chunks(64)
        .flat_map_iter(model::simulate_batch)
        .map(|jump| Evaluation::of(&jump, args.enforce_slip))
        .collect();
    let stdout = std::io::stdout();
    let mut out = BufWriter::new(stdout.lock());
    for result in &results {
        write_json_line(&mut out, result)?;
    }
    out.flush()
        .map_err(|e| UsageError::field(None, format!("cannot write stdout: {e}")))
}

fn write_json_line(out: &mut impl Write, value: &Evaluation) -> Result<(), UsageError> {
    serde_json::to_writer(&mut *out, value)
        .map_err(|e| UsageError::field(None, format!("cannot write stdout: {e}")))?;
    out.write_all(b"\n")
        .map_err(|e| UsageError::field(None, format!("cannot write stdout: {e}")))
}

fn print_json_line(value: &Evaluation) -> Result<(), UsageError> {
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    write_json_line(&mut out, value)
}
