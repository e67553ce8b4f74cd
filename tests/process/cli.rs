//! `evojump simulate` as a user runs it: the real binary, its stdout, stderr and exit code.

use std::io::Write;
use std::process::{Command, Output, Stdio};

fn simulate(args: &[&str], stdin: Option<&str>) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_evojump"))
        .arg("simulate")
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary starts");
    if let Some(input) = stdin {
        child
            .stdin
            .take()
            .expect("stdin is piped")
            .write_all(input.as_bytes())
            .expect("stdin takes the input");
    }
    child.wait_with_output().expect("the binary exits")
}

/// `evojump simulate --genomes PATH` on `threads` rayon threads.
fn simulate_on(path: &std::path::Path, threads: &str) -> Output {
    Command::new(env!("CARGO_BIN_EXE_evojump"))
        .args(["simulate", "--genomes", path.to_str().unwrap()])
        .env("RAYON_NUM_THREADS", threads)
        .output()
        .expect("the binary runs")
}

fn json(output: &Output) -> serde_json::Value {
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    serde_json::from_slice(&output.stdout).expect("stdout is one JSON object")
}

/// Exit code 2, nothing on stdout, one stderr line that contains `needle`.
fn rejected(output: &Output, needle: &str) {
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(2), "stderr: {stderr}");
    assert!(
        output.stdout.is_empty(),
        "stdout: {}",
        String::from_utf8_lossy(&output.stdout)
    );
    assert_eq!(stderr.trim_end().lines().count(), 1, "one line: {stderr}");
    assert!(stderr.contains(needle), "{needle:?} not in: {stderr}");
}

#[test]
fn a_preset_and_the_same_genome_give_the_published_jump() {
    let preset = json(&simulate(&["--preset", "crouch"], None));
    let genome = json(&simulate(
        &[
            "--genome",
            r#"{"y_b0": 0.119, "i_h": [-7.5], "i_k": [12.0]}"#,
        ],
        None,
    ));
    assert_eq!(preset, genome);
    let height = preset["height"].as_f64().unwrap();
    assert!((height - 0.67109).abs() < 5e-4, "height {height}");
    assert_eq!(preset["end_reason"], "liftoff");
    for key in ["slip", "knee_stop", "thigh_max", "shank_min"] {
        assert!(preset["penalties"][key].is_f64(), "penalties.{key}");
    }
    let stdin = json(&simulate(
        &["--genome", "-"],
        Some(r#"{"y_b0": 0.119, "i_h": [-7.5], "i_k": [12.0]}"#),
    ));
    assert_eq!(stdin, preset);
}

#[test]
fn bad_genomes_exit_2_naming_the_field() {
    let cases = [
        (r#"{"y_b0": 0.12"#, "JSON"),
        (r#"{"y_b0": 0.12, "foo": 1}"#, "field `foo`"),
        (r#"{"i_h": [-7.5], "i_k": [12.0]}"#, "y_b0"),
        (
            r#"{"y_b0": 0.12, "i_h": [-7.5, 1.0], "i_k": [12.0]}"#,
            "field `i_h`",
        ),
        (r#"{"y_b0": 1e999}"#, "field `y_b0`"),
        (r#"{"y_b0": NaN}"#, "JSON"),
        (r#"{"y_b0": 0.5}"#, "field `y_b0`"),
        (r#"[1, 2]"#, "object"),
    ];
    for (genome, needle) in cases {
        rejected(&simulate(&["--genome", genome], None), needle);
    }
}

#[test]
fn a_jsonl_batch_gives_one_line_per_genome_in_order_as_single_runs_do() {
    // Mixed kinds (rigid and SEA hips, centred and offset feet, several profiles) so that the
    // batch kernel groups and refills lanes; each line must equal its single run.
    let mut lines = Vec::new();
    for k in 0..24 {
        let y_b0 = 0.11 + 0.005 * f64::from(k % 7);
        let rho = k % 3 == 0;
        let x_f0 = if k % 5 == 0 { 0.01 } else { 0.0 };
        let knee = 6.0 + f64::from(k % 4) * 2.0;
        lines.push(if rho {
            format!(
                r#"{{"y_b0": {y_b0}, "x_f0": {x_f0}, "rho": 1, "n_h": 77.6, "n_k": 77.5, "K_t": 54.5, "K_s": 54.7}}"#
            )
        } else {
            format!(
                r#"{{"y_b0": {y_b0}, "x_f0": {x_f0}, "i_h": [1.0, -7.5], "t_h": [0.1], "i_k": [{knee}, 12.0], "t_k": [0.1]}}"#
            )
        });
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("genomes.jsonl");
    std::fs::write(&path, lines.join("\n") + "\n").unwrap();
    let output = simulate(&["--genomes", path.to_str().unwrap()], None);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let batch: Vec<serde_json::Value> = String::from_utf8(output.stdout)
        .unwrap()
        .lines()
        .map(|line| serde_json::from_str(line).unwrap())
        .collect();
    assert_eq!(batch.len(), lines.len());
    for (line, result) in lines.iter().zip(&batch) {
        // A single run also reports the jump mode; the batch (vector kernel, no recorder)
        // does not: everything else is the same.
        let mut single = json(&simulate(&["--genome", line], None));
        assert!(single["mode"].is_string(), "{line}");
        single.as_object_mut().unwrap().remove("mode");
        assert_eq!(&single, result, "{line}");
    }
}

#[test]
fn a_long_batch_keeps_its_order_across_rounds_and_threads() {
    // 1 100 genomes: on one thread, four rounds of one 275-leg chunk; on two, rounds of two
    // 138-leg chunks. Each genome's line must not depend on how the input was cut.
    let lines: Vec<String> = (0..1100)
        .map(|k| {
            let y_b0 = 0.105 + 0.00002 * f64::from(k);
            let knee = 8.0 + 0.5 * f64::from(k % 13);
            format!(r#"{{"y_b0": {y_b0}, "i_h": [-7.5], "i_k": [{knee}]}}"#)
        })
        .collect();
    let dir = tempfile::tempdir().unwrap();
    let batch = |lines: &[String], threads: &str| -> Vec<String> {
        let path = dir.path().join(format!("g{}-{threads}.jsonl", lines.len()));
        std::fs::write(&path, lines.join("\n") + "\n").unwrap();
        let output = simulate_on(&path, threads);
        assert!(
            output.status.success(),
            "{}",
            String::from_utf8_lossy(&output.stderr)
        );
        String::from_utf8(output.stdout)
            .unwrap()
            .lines()
            .map(str::to_owned)
            .collect()
    };
    let one = batch(&lines, "1");
    assert_eq!(one.len(), lines.len());
    assert_eq!(batch(&lines, "2"), one);
    // The first 70 alone (a single chunk) give the first 70 lines.
    assert_eq!(batch(&lines[..70], "1"), one[..70]);
    // Spot checks against single runs, one per round.
    for k in [0, 300, 700, 1099] {
        let mut single = json(&simulate(&["--genome", &lines[k]], None));
        single.as_object_mut().unwrap().remove("mode");
        let result: serde_json::Value = serde_json::from_str(&one[k]).unwrap();
        assert_eq!(single, result, "genome {k}");
    }
    // Distinct genomes, distinct lines: a swap of two results would show.
    let distinct: std::collections::HashSet<&String> = one.iter().collect();
    assert_eq!(distinct.len(), one.len());
}

#[test]
fn a_bad_line_in_a_batch_names_its_line_and_prints_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("genomes.jsonl");
    std::fs::write(&path, "{\"y_b0\": 0.12}\n{\"y_b0\": 0.12, \"bar\": 2}\n").unwrap();
    let output = simulate(&["--genomes", path.to_str().unwrap()], None);
    rejected(&output, "line 2");
    rejected(&output, "bar");
    // After several rounds have run (601 lines on one thread: rounds of 151 legs), a bad last
    // line still prints nothing but its error.
    let mut lines = vec!["{\"y_b0\": 0.12}"; 600];
    lines.push("{\"y_b0\": 0.12, \"n_h\": -3}");
    std::fs::write(&path, lines.join("\n") + "\n").unwrap();
    let output = simulate_on(&path, "1");
    rejected(&output, "line 601");
    rejected(&output, "n_h");
    // Lines are parsed in parallel: of two bad lines in one round (two threads, rounds of
    // 150), the first in the file is the one named, however the threads' work interleaves.
    let mut lines = vec!["{\"y_b0\": 0.12}"; 600];
    lines[19] = "{\"y_b0\": 0.12, \"n_h\": -3}";
    lines[129] = "{\"y_b0\": 0.12, \"bar\": 2}";
    std::fs::write(&path, lines.join("\n") + "\n").unwrap();
    for _ in 0..5 {
        let output = simulate_on(&path, "2");
        rejected(&output, "line 20");
        rejected(&output, "n_h");
    }
}

#[test]
fn a_named_robot_carries_its_rigid_hip_gear_ratio_to_genomes_that_set_none() {
    let preset = json(&simulate(
        &["--preset", "cmj", "--robot", "paper-fit"],
        None,
    ));
    let height = preset["height"].as_f64().unwrap();
    assert!((height - 0.7516).abs() < 5e-5, "height {height}");
    assert_eq!(preset["mode"], "countermovement");
    let crouch = r#"{"y_b0": 0.119, "i_h": [-7.5], "i_k": [12.0]}"#;
    let implicit = json(&simulate(
        &["--genome", crouch, "--robot", "paper-fit"],
        None,
    ));
    let explicit = json(&simulate(
        &[
            "--genome",
            r#"{"y_b0": 0.119, "i_h": [-7.5], "i_k": [12.0], "n_h": 31.54}"#,
            "--robot",
            "paper-fit",
        ],
        None,
    ));
    assert_eq!(implicit, explicit);
    assert!((implicit["height"].as_f64().unwrap() - 0.6697).abs() < 5e-5);
    // A genome that sets n_h keeps it.
    let own = json(&simulate(
        &[
            "--genome",
            r#"{"y_b0": 0.119, "i_h": [-7.5], "i_k": [12.0], "n_h": 33}"#,
            "--robot",
            "paper-fit",
        ],
        None,
    ));
    assert_ne!(own["height"], implicit["height"]);
    assert_eq!(
        json(&simulate(
            &["--preset", "crouch", "--robot", "prototype"],
            None
        )),
        json(&simulate(&["--preset", "crouch"], None))
    );
}

#[test]
fn an_unknown_robot_name_is_rejected_naming_the_known_ones() {
    rejected(
        &simulate(&["--preset", "crouch", "--robot", "paper"], None),
        "prototype, paper-fit",
    );
}

/// `evojump simulate --genomes … | head`, `evojump openapi | head`: the reader goes away,
/// and evojump ends as a Unix filter does — by SIGPIPE, nothing on stderr — not with a
/// panic or an error message.
#[cfg(unix)]
#[test]
fn a_closed_pipe_ends_evojump_quietly() {
    use std::os::unix::process::ExitStatusExt;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("genomes.jsonl");
    // Some 300 kB of output (the openapi document is 145 kB): more than a pipe holds, so a
    // write comes after the close.
    std::fs::write(&path, vec!["{\"y_b0\": 0.12}"; 700].join("\n") + "\n").unwrap();
    for args in [
        vec!["simulate", "--genomes", path.to_str().unwrap()],
        vec!["openapi"],
    ] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_evojump"))
            .args(&args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("the binary runs");
        drop(child.stdout.take());
        let output = child.wait_with_output().expect("the binary ends");
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(stderr.is_empty(), "{args:?}: stderr {stderr}");
        assert_eq!(output.status.signal(), Some(libc::SIGPIPE), "{args:?}");
    }
}

/// Run `evojump` with `args`, no input.
fn evojump(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_evojump"))
        .args(args)
        .stdin(Stdio::null())
        .output()
        .expect("the evojump binary runs")
}

#[test]
fn argument_errors_exit_2_with_one_line_naming_the_flag_and_its_range() {
    let cases: [(&[&str], &[&str]); 5] = [
        (
            &["--population", "-5"],
            &["--population", "from 2 to 10000, got -5"],
        ),
        (&["--population=-5"], &["from 2 to 10000, got -5"]),
        (
            &["--trials", "0"],
            &["'--trials <TRIALS>'", "from 1 to 1000, got 0"],
        ),
        (&["--generations", "10001"], &["from 1 to 10000"]),
        (
            &["--seed", "9007199254740992"],
            &["from 0 to 9007199254740991"],
        ),
    ];
    for (flag, needles) in cases {
        let output = evojump(&[&["run", "--preset", "crouch"], flag].concat());
        for needle in needles {
            rejected(&output, needle);
        }
    }
}

#[test]
fn run_help_names_all_four_optimisers() {
    let output = evojump(&["run", "--help"]);
    assert_eq!(output.status.code(), Some(0));
    let help = String::from_utf8_lossy(&output.stdout);
    for name in ["GA", "DE", "CMA-ES", "MAP-Elites"] {
        assert!(help.contains(name), "run --help lacks {name}: {help}");
    }
    assert!(!help.contains("Run a GA search"), "{help}");
}
