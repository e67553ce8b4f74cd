//! `evojump` as processes: `serve` on a free port (its URL read from the line it prints),
//! `worker`, and a small HTTP client to submit a job and wait for it. Every process is
//! killed (SIGKILL) when its handle is dropped.

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use serde_json::Value;

pub const BIN: &str = env!("CARGO_BIN_EXE_evojump");

/// A child process killed (SIGKILL) when dropped.
pub struct Process {
    child: Child,
}

impl Process {
    pub fn new(child: Child) -> Process {
        Process { child }
    }

    pub fn id(&self) -> u32 {
        self.child.id()
    }

    /// Wait for the process to exit on its own.
    pub fn wait(&mut self) -> std::process::ExitStatus {
        self.child.wait().expect("wait for the process")
    }

    pub fn kill(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Drop for Process {
    fn drop(&mut self) {
        self.kill();
    }
}

/// Start `evojump serve --bind 127.0.0.1:0` with `args`, its log (at `warn`) to `stderr`;
/// returns the process and the base URL from its first line, `evojump listening on URL`.
pub fn serve(args: &[&str], stderr: impl Into<Stdio>) -> (Process, String) {
    let mut child = Command::new(BIN)
        .args(["serve", "--bind", "127.0.0.1:0"])
        .args(args)
        .env("RUST_LOG", "warn")
        .stdout(Stdio::piped())
        .stderr(stderr)
        .spawn()
        .expect("start evojump serve");
    let stdout = child.stdout.take().expect("piped stdout");
    let process = Process::new(child);
    // The rest of stdout is read (and dropped) as long as the server lives, so a later line
    // never meets a closed pipe.
    let (sender, receiver) = mpsc::channel();
    std::thread::spawn(move || {
        let mut lines = BufReader::new(stdout).lines();
        if let Some(first) = lines.next() {
            let _ = sender.send(first.unwrap_or_default());
        }
        lines.for_each(drop);
    });
    let line = receiver
        .recv_timeout(Duration::from_secs(30))
        .expect("the server printed its first line within 30 s");
    let url = line
        .trim()
        .strip_prefix("evojump listening on ")
        .unwrap_or_else(|| panic!("unexpected first line {line:?}"))
        .to_string();
    (process, url)
}

/// Start `evojump worker` with `args`, its output dropped.
pub fn worker(args: &[&str]) -> Process {
    let child = Command::new(BIN)
        .arg("worker")
        .args(args)
        .env("RUST_LOG", "warn")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("start evojump worker");
    Process::new(child)
}

/// An HTTP client that answers every status (tests check them).
fn agent() -> ureq::Agent {
    ureq::Agent::config_builder()
        .http_status_as_error(false)
        .build()
        .into()
}

/// GET a URL: status, headers, body text.
pub fn fetch(url: &str) -> (u16, ureq::http::HeaderMap, String) {
    let mut response = agent()
        .get(url)
        .call()
        .unwrap_or_else(|e| panic!("GET {url}: {e}"));
    let status = response.status().as_u16();
    let headers = response.headers().clone();
    let body = response.body_mut().read_to_string().expect("body text");
    (status, headers, body)
}

/// GET that must answer 200; the body as text.
pub fn get_text(url: &str) -> String {
    let (status, _, body) = fetch(url);
    assert_eq!(status, 200, "GET {url}: {body}");
    body
}

/// GET that must answer 200 with JSON.
pub fn get_json(url: &str) -> Value {
    serde_json::from_str(&get_text(url)).expect("JSON body")
}

/// `POST /jobs` (with the bearer `token` if given), which must answer 201; the job's id.
pub fn submit(url: &str, spec: &Value, token: Option<&str>) -> i64 {
    let mut request = agent().post(&format!("{url}/jobs"));
    if let Some(token) = token {
        request = request.header("Authorization", &format!("Bearer {token}"));
    }
    let mut response = request.send_json(spec).expect("POST /jobs");
    let body: Value = response.body_mut().read_json().expect("JSON body");
    assert_eq!(response.status().as_u16(), 201, "POST /jobs: {body}");
    body["id"].as_i64().expect("job id")
}

/// Poll `GET /jobs/{id}/best` until the job is done (panics if it ends otherwise or after
/// `limit`); returns that answer.
pub fn wait_done(url: &str, id: i64, limit: Duration) -> Value {
    let started = Instant::now();
    loop {
        let best = get_json(&format!("{url}/jobs/{id}/best"));
        match best["status"].as_str() {
            Some("done") => return best,
            Some("queued" | "running") => {}
            other => panic!("job {id} ended as {other:?}: {best}"),
        }
        assert!(
            started.elapsed() < limit,
            "job {id} not done after {limit:?}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}
