//! `evojump simulate`: one genome (or a JSONL batch) → the jump as JSON.

use std::io::{Read, Write};

use rayon::prelude::*;

use super::UsageError;
use crate::config::SimulateArgs;
use crate::model::{self, Genome, Leg, NamedRobot, Robot, RobotInput, Trajectory, Variant};
use crate::problem::{Evaluation, mode, published};

/// Parse one genome from JSON; the error names the field. The usual flat line is read by
/// [`genome_line`](super::genome_line), to the same genome; any other by the general parser.
pub fn parse_genome(text: &str) -> Result<Genome, UsageError> {
    if let Some(genome) = super::genome_line::parse(text) {
        return Ok(genome);
    }
    crate::json::parse(text.as_bytes())
        .map_err(|e| UsageError::field(e.field, format!("invalid genome JSON: {}", e.message)))
}

/// Read a robot argument (a name, inline JSON, `@file` or `-`) as written; errors name
/// `robot.…`. A named robot comes back with every field written out.
pub fn parse_robot_input(value: &str) -> Result<RobotInput, UsageError> {
    if let Some(named) = Robot::named(value) {
        return Ok(named.robot.to_input());
    }
    let text = read_argument(value)?;
    if !text.trim_start().starts_with('{') {
        return Err(UsageError::field(
            Some("robot".into()),
            format!(
                "unknown robot {value:?}: expected {} or a JSON object of its fields",
                Robot::NAMED.map(|named| named.name).join(", ")
            ),
        ));
    }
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

/// The named robot of a robot argument, if it is a name.
pub fn named_robot(value: &str) -> Option<NamedRobot> {
    Robot::named(value)
}

/// `evojump robot NAME`: a named robot, every field, as pretty JSON.
pub fn print_robot(name: &str) -> Result<(), UsageError> {
    let named = Robot::named(name).ok_or_else(|| {
        UsageError::field(
            Some("name".into()),
            format!(
                "unknown robot {name:?}: expected {}",
                Robot::NAMED.map(|named| named.name).join(", ")
            ),
        )
    })?;
    if named.n_h != model::params::N_H_PROTOTYPE {
        eprintln!(
            "evojump robot: {} goes with the rigid hip's gear ratio n_h = {} (a genome gene, \
             not a robot field)",
            named.name, named.n_h
        );
    }
    let text = serde_json::to_string_pretty(&named.robot)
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
    let rigid_hip_n_h = args.robot.as_deref().and_then(named_robot).map(|n| n.n_h);
    if let Some(path) = &args.genomes {
        if args.trajectory.is_some() {
            return Err(UsageError::field(
                Some("trajectory".into()),
                "--trajectory needs a single genome (--genome or --preset)".into(),
            ));
        }
        return run_batch(path, args, &robot, rigid_hip_n_h);
    }
    let genome = match (&args.genome, &args.preset) {
        (Some(value), _) => {
            let text = read_argument(value)?;
            with_n_h(parse_genome(&text)?, &text, rigid_hip_n_h)
        }
        (None, Some(name)) => published::genome(name)
            .map(|genome| with_n_h(genome, "{}", rigid_hip_n_h))
            .ok_or_else(|| {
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
    let (jump, mode) = match &args.trajectory {
        None => mode::simulate(&leg),
        Some(path) => {
            let mut trajectory = Trajectory::every(args.stride);
            let simulated = mode::simulate_with(&leg, &mut trajectory);
            super::write_trajectory_csv(path, &trajectory.samples).map_err(|e| {
                UsageError::field(
                    Some("trajectory".into()),
                    format!("cannot write {}: {e}", path.display()),
                )
            })?;
            simulated
        }
    };
    print_json_line(&Evaluation::of(&jump, args.enforce_slip).with_mode(mode))
}

/// A named robot's rigid-hip gear ratio for a ρ = 0 genome without its own robot whose JSON
/// `text` does not set `n_h` (`docs/model.md`, "The paper-fit robot").
fn with_n_h(mut genome: Genome, text: &str, rigid_hip_n_h: Option<f64>) -> Genome {
    if let Some(n_h) = rigid_hip_n_h {
        let sets_n_h = serde_json::from_str::<serde_json::Value>(text)
            .ok()
            .and_then(|value| value.get("n_h").map(|_| ()))
            .is_some();
        if genome.rho == 0 && genome.robot.is_none() && !sets_n_h {
            genome.n_h = n_h;
        }
    }
    genome
}

fn run_batch(
    path: &str,
    args: &SimulateArgs,
    robot: &Robot,
    rigid_hip_n_h: Option<f64>,
) -> Result<(), UsageError> {
    let text = if path == "-" {
        read_argument("-")?
    } else {
        read_argument(&format!("@{path}"))?
    };
    // The legs go through the batch kernel (vector lanes) in rounds of one chunk per thread,
    // parsed and validated just before their round runs (in parallel, into one buffer every
    // round reuses): a leg is some 700 bytes, and holding every line's leg at once costs
    // page faults and copies. A chunk is a quarter of a thread's share, so that a lane idles
    // at a batch's end only four times per thread, and at most `MAX_CHUNK` legs, so that the
    // buffer stays near the cache. Only the results (128 bytes a line) are kept, and written
    // once every line has been read: a bad line prints nothing on stdout (the first bad line
    // in file order is reported, after the rounds before it have run). Parsing and writing
    // run on every thread, as their share of a run grows with the threads.
    const MAX_CHUNK: usize = 2048;
    let lines: Vec<(usize, &str)> = text
        .lines()
        .enumerate()
        .filter(|(_, line)| !line.trim().is_empty())
        .collect();
    let threads = rayon::current_num_threads();
    let chunk = lines.len().div_ceil(threads * 4).clamp(64, MAX_CHUNK);
    let mut built: Vec<Result<Leg, UsageError>> = Vec::new();
    let mut jumps: Vec<model::Jump> = Vec::with_capacity(lines.len());
    for round in lines.chunks(chunk * threads) {
        round
            .par_iter()
            .map(|&(index, line)| {
                let at_line = |e: UsageError| e.at_line(index + 1);
                let genome = with_n_h(parse_genome(line).map_err(at_line)?, line, rigid_hip_n_h);
                leg(&genome, args.model, robot).map_err(at_line)
            })
            .collect_into_vec(&mut built);
        let legs = built
            .iter()
            .map(Result::as_ref)
            .collect::<Result<Vec<&Leg>, _>>()
            .map_err(UsageError::clone)?;
        let results: Vec<Vec<model::Jump>> =
            legs.par_chunks(chunk).map(model::simulate_batch).collect();
        jumps.extend(results.into_iter().flatten());
    }
    let mut out = std::io::stdout().lock();
    // Formatted in parallel, a window of lines at a time (each thread's text some 100 kB),
    // each text written whole.
    const LINES_PER_TEXT: usize = 256;
    for window in jumps.chunks(LINES_PER_TEXT * threads * 4) {
        let texts = window
            .par_chunks(LINES_PER_TEXT)
            .map(|jumps| {
                let mut text = Vec::with_capacity(jumps.len() * 512);
                for jump in jumps {
                    write_evaluation_line(&mut text, &Evaluation::of(jump, args.enforce_slip));
                }
                Ok::<_, UsageError>(text)
            })
            .collect::<Result<Vec<Vec<u8>>, UsageError>>()?;
        for text in &texts {
            out.write_all(text)
                .map_err(|e| UsageError::field(None, format!("cannot write stdout: {e}")))?;
        }
    }
    out.flush()
        .map_err(|e| UsageError::field(None, format!("cannot write stdout: {e}")))
}

/// One [`Evaluation`] as `serde_json` writes it, and a newline, into `out`: the same bytes
/// (a test holds it to `serde_json::to_vec`), the keys written whole rather than through the
/// serializer's escaping, and the numbers by `serde_json`'s own formatter (`CompactFormatter`,
/// null where not finite).
fn write_evaluation_line(out: &mut Vec<u8>, value: &Evaluation) {
    use serde_json::ser::{CompactFormatter, Formatter};
    // Every field by name, so that a field added to `Evaluation` does not compile here
    // until it is written.
    let Evaluation {
        height,
        foot_clearance,
        fitness,
        liftoff_time,
        liftoff_height,
        liftoff_velocity,
        y_min,
        slip_fraction,
        energy_used,
        energy_elec,
        energy_copper,
        power_peak,
        end_reason,
        penalties,
        mode,
    } = value;
    let crate::problem::PenaltyReport {
        slip,
        knee_stop,
        thigh_max,
        shank_min,
    } = penalties;
    let number = |out: &mut Vec<u8>, key: &[u8], x: Option<f64>| {
        out.extend_from_slice(key);
        match x {
            // Writing into a `Vec` cannot fail.
            Some(x) if x.is_finite() => drop(CompactFormatter.write_f64(out, x)),
            _ => out.extend_from_slice(b"null"),
        }
    };
    number(out, b"{\"height\":", Some(*height));
    number(out, b",\"foot_clearance\":", Some(*foot_clearance));
    number(out, b",\"fitness\":", Some(*fitness));
    number(out, b",\"liftoff_time\":", *liftoff_time);
    number(out, b",\"liftoff_height\":", *liftoff_height);
    number(out, b",\"liftoff_velocity\":", *liftoff_velocity);
    number(out, b",\"y_min\":", Some(*y_min));
    number(out, b",\"slip_fraction\":", Some(*slip_fraction));
    number(out, b",\"energy_used\":", Some(*energy_used));
    number(out, b",\"energy_elec\":", Some(*energy_elec));
    number(out, b",\"energy_copper\":", Some(*energy_copper));
    number(out, b",\"power_peak\":", Some(*power_peak));
    out.extend_from_slice(b",\"end_reason\":");
    drop(serde_json::to_writer(&mut *out, end_reason));
    number(out, b",\"penalties\":{\"slip\":", Some(*slip));
    number(out, b",\"knee_stop\":", Some(*knee_stop));
    number(out, b",\"thigh_max\":", Some(*thigh_max));
    number(out, b",\"shank_min\":", Some(*shank_min));
    out.push(b'}');
    if let Some(mode) = mode {
        out.extend_from_slice(b",\"mode\":");
        drop(serde_json::to_writer(&mut *out, mode));
    }
    out.extend_from_slice(b"}\n");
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

#[cfg(test)]
mod tests {
    use super::write_evaluation_line;
    use crate::problem::{Evaluation, JumpMode, PenaltyReport};

    /// The fast writer gives `serde_json`'s bytes, on numbers of every kind (zeros of both
    /// signs, subnormals, the extremes, non-finite ones, which JSON writes as null), absent
    /// liftoff values, every end reason and one that needs escaping, with and without a mode.
    #[test]
    fn the_evaluation_line_is_serde_jsons() {
        let special = [
            0.0,
            -0.0,
            1.0,
            -1.5,
            5e-324,
            -2.2250738585072014e-308,
            f64::MAX,
            f64::MIN_POSITIVE,
            0.1 + 0.2,
            123456789.0,
            1e21,
            1e-7,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        let mut next = crate::cli::xorshift(0x9e37_79b9_7f4a_7c15_u64);
        let reasons = [
            "liftoff",
            "extension",
            "collapse",
            "timeout",
            "odd \"one\"\n",
        ];
        let modes = [
            None,
            Some(JumpMode::Crouch),
            Some(JumpMode::Countermovement),
            Some(JumpMode::Catapult),
            Some(JumpMode::None),
        ];
        for case in 0..5000 {
            let mut x = || {
                let r = next();
                match r % 3 {
                    0 => special[(r >> 8) as usize % special.len()],
                    1 => f64::from_bits(r.rotate_left(29) ^ 0x5555_5555_5555_5555),
                    _ => (r >> 11) as f64 / (1u64 << 53) as f64 * 10.0 - 5.0,
                }
            };
            // Absent where the value's own bits say so (a third of the time).
            let maybe = |x: f64| (!x.to_bits().is_multiple_of(3)).then_some(x);
            let value = Evaluation {
                height: x(),
                foot_clearance: x(),
                fitness: x(),
                liftoff_time: maybe(x()),
                liftoff_height: maybe(x()),
                liftoff_velocity: maybe(x()),
                y_min: x(),
                slip_fraction: x(),
                energy_used: x(),
                energy_elec: x(),
                energy_copper: x(),
                power_peak: x(),
                end_reason: reasons[case % reasons.len()].to_owned(),
                penalties: PenaltyReport {
                    slip: x(),
                    knee_stop: x(),
                    thigh_max: x(),
                    shank_min: x(),
                },
                mode: modes[(case / 5) % modes.len()],
            };
            let mut fast = Vec::new();
            write_evaluation_line(&mut fast, &value);
            let mut expected = serde_json::to_vec(&value).expect("an evaluation serialises");
            expected.push(b'\n');
            assert_eq!(
                String::from_utf8_lossy(&fast),
                String::from_utf8_lossy(&expected),
                "case {case}"
            );
        }
    }
}
