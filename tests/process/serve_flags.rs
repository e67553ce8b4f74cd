//! `evojump serve` refuses what it must before serving: bad flags exit 2 naming the flag, a
//! public bind needs a token (or `--allow-anonymous-writes`), tokens are long and not the
//! placeholders of `deploy/`, and `--cors-origin '*'` starts instead of panicking.

use std::io::{BufRead, BufReader};
use std::process::{Command, Output, Stdio};

const BIN: &str = env!("CARGO_BIN_EXE_evojump");

/// `evojump serve ARGS` with none of the `EVOJUMP_` settings of the environment.
fn serve(args: &[&str], env: &[(&str, &str)], dir: &tempfile::TempDir) -> Command {
    let mut command = Command::new(BIN);
    command.arg("serve").args(args);
    for (name, _) in std::env::vars() {
        if name.starts_with("EVOJUMP_") {
            command.env_remove(name);
        }
    }
    let database = format!("sqlite://{}", dir.path().join("db").display());
    command
        .env("EVOJUMP_DATABASE", database)
        .env("EVOJUMP_WORKERS", "0")
        .env("RUST_LOG", "warn")
        .envs(env.iter().copied())
        .stdin(Stdio::null());
    command
}

/// Exit code 2 and a stderr that names `flag` (and says why: `why`).
fn refused(output: &Output, flag: &str, why: &str) {
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(2), "stderr: {stderr}");
    assert!(stderr.contains(flag), "{flag} not named: {stderr}");
    assert!(stderr.contains(why), "{why:?} not said: {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}

fn run(args: &[&str], env: &[(&str, &str)]) -> Output {
    let dir = tempfile::tempdir().expect("temp dir");
    serve(args, env, &dir).output().expect("the binary runs")
}

#[test]
fn bad_flag_values_exit_2_naming_the_flag() {
    for (args, flag, why) in [
        (&["--lease", "0s"][..], "--lease", "1s"),
        (&["--lease", "999ms"][..], "--lease", "1s"),
        (&["--lease", "soon"][..], "--lease", ""),
        (&["--workers", "100000"][..], "--workers", "0 to 1024"),
        (&["--threads", "0"][..], "--threads", "1 to 1024"),
        (
            &["--cors-origin", "evil.example"][..],
            "--cors-origin",
            "scheme://host",
        ),
        (
            &["--cors-origin", "https://a.example/path"][..],
            "--cors-origin",
            "no path",
        ),
        (
            &["--cors-origin", "https://a.example:99999"][..],
            "--cors-origin",
            "origin",
        ),
        (&["--request-timeout", "0s"][..], "--request-timeout", "1s"),
        (
            &["--commit-generations", "0"][..],
            "--commit-generations",
            "1 to 1000",
        ),
        (
            &["--commit-generations", "1001"][..],
            "--commit-generations",
            "1 to 1000",
        ),
        (
            &["--commit-generations", "many"][..],
            "--commit-generations",
            "1 to 1000",
        ),
        (
            &["--commit-interval", "61s"][..],
            "--commit-interval",
            "0s to 60s",
        ),
        (&["--commit-interval", "soon"][..], "--commit-interval", ""),
        (
            &["--max-evaluations-per-job", "0"][..],
            "--max-evaluations-per-job",
            "0",
        ),
        (&["--max-steps", "9"][..], "--max-steps", "9"),
        (
            &["--max-concurrent-simulations", "0"][..],
            "--max-concurrent-simulations",
            "0",
        ),
        (&["--token", "short"][..], "--token", "at least 16 bytes"),
        (
            &["--token", "CHANGE-ME-CHANGE-ME-CHANGE-ME"][..],
            "--token",
            "placeholder",
        ),
    ] {
        refused(&run(args, &[]), flag, why);
    }
    // The same rules hold for the environment.
    refused(
        &run(&[], &[("EVOJUMP_TOKEN", "change-me")]),
        "--token",
        "placeholder",
    );
    refused(&run(&[], &[("EVOJUMP_LEASE", "0s")]), "--lease", "1s");
    refused(
        &run(&[], &[("EVOJUMP_COMMIT_GENERATIONS", "0")]),
        "--commit-generations",
        "1 to 1000",
    );
    refused(
        &run(&[], &[("EVOJUMP_COMMIT_INTERVAL", "2m")]),
        "--commit-interval",
        "0s to 60s",
    );
}

/// `evojump worker` shares the database flags, group commit included, and their rules.
#[test]
fn worker_group_commit_flags_are_validated_too() {
    let dir = tempfile::tempdir().expect("temp dir");
    for (args, flag, why) in [
        (
            &["--commit-generations", "0"][..],
            "--commit-generations",
            "1 to 1000",
        ),
        (
            &["--commit-interval", "1h"][..],
            "--commit-interval",
            "0s to 60s",
        ),
    ] {
        let output = Command::new(BIN)
            .arg("worker")
            .args(args)
            .env(
                "EVOJUMP_DATABASE",
                format!("sqlite://{}", dir.path().join("db").display()),
            )
            .env_remove("EVOJUMP_COMMIT_GENERATIONS")
            .env_remove("EVOJUMP_COMMIT_INTERVAL")
            .stdin(Stdio::null())
            .output()
            .expect("the binary runs");
        refused(&output, flag, why);
    }
}

#[test]
fn a_public_bind_without_a_token_is_refused_unless_anonymous_writes_are_allowed() {
    refused(
        &run(&["--bind", "0.0.0.0:0"], &[]),
        "--bind",
        "EVOJUMP_TOKEN",
    );
    refused(
        &run(
            &[
                "--bind",
                "127.0.0.1:0",
                "--database",
                "postgres://u:CHANGE-ME@db/evojump",
            ],
            &[],
        ),
        "--database",
        "placeholder",
    );
    for (args, env, log) in [
        (
            &["--bind", "0.0.0.0:0", "--allow-anonymous-writes"][..],
            &[][..],
            "ANONYMOUS",
        ),
        (
            &["--bind", "0.0.0.0:0"][..],
            &[("EVOJUMP_TOKEN", "0123456789abcdef0123")][..],
            "bearer token",
        ),
        (
            &["--bind", "127.0.0.1:0", "--cors-origin", "*"][..],
            &[][..],
            "loopback only",
        ),
    ] {
        let dir = tempfile::tempdir().expect("temp dir");
        let mut child = serve(args, env, &dir)
            .env("RUST_LOG", "info")
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start serve");
        let mut line = String::new();
        BufReader::new(child.stdout.take().expect("stdout"))
            .read_line(&mut line)
            .expect("read the listening line");
        let _ = child.kill();
        let output = child.wait_with_output().expect("exits");
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(
            line.starts_with("evojump listening on http://"),
            "{args:?}: {line:?} {stderr}"
        );
        assert!(
            stderr.contains(log),
            "{args:?}: the log does not say {log:?}: {stderr}"
        );
    }
}
