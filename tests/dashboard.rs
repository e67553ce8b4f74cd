//! The dashboard as a person uses it: `evojump serve` (with a write token) and two finished
//! small jobs, driven in headless Chromium over the DevTools protocol. The test loads the job
//! list, submits the form (without a token, with a bad value, then for real), clicks through to
//! a job, sorts its trials, opens a trial and its jump (plays the animation, moves the slider),
//! the best jump, and compares the two jobs. On every page it checks that the charts drew
//! (coloured pixels on their canvases, SVG elements), that labels and numbers match the API,
//! and that a hostile job name shows as text. Screenshots go to `target/screenshots/`.
//!
//! Without `/usr/bin/chromium` the test says "SKIPPED" (and `.ci/run`, which installs Debian's
//! `chromium`, fails when it was skipped there).

#[path = "support/skip.rs"]
mod skip;

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use serde_json::{Value, json};

const BIN: &str = env!("CARGO_BIN_EXE_evojump");
const CHROMIUM: &str = "/usr/bin/chromium";
const TOKEN: &str = "dashboard-test-token";
/// A job name that would run script if the page ever used it as HTML.
const HOSTILE_NAME: &str = "crouch <img src=x onerror=\"window.__pwned=1\"> & \"friends\"";

/// A child process killed when dropped.
struct Process(Child);

impl Drop for Process {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn screenshots_dir() -> PathBuf {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/screenshots");
    std::fs::create_dir_all(&dir).expect("create target/screenshots");
    dir
}

// ---- the server ------------------------------------------------------------------------------

/// Start `evojump serve` on a free port with a write token; returns it and its base URL.
fn serve(dir: &Path) -> (Process, String) {
    let log = std::fs::File::create(screenshots_dir().join("server.log")).expect("server log");
    let mut child = Command::new(BIN)
        .args(["serve", "--bind", "127.0.0.1:0", "--workers", "2"])
        .arg("--database")
        .arg(format!("sqlite://{}", dir.join("db").display()))
        .args(["--token", TOKEN])
        .env("RUST_LOG", "warn")
        .stdout(Stdio::piped())
        .stderr(log)
        .spawn()
        .expect("start evojump serve");
    let stdout = child.stdout.take().expect("piped stdout");
    let (sender, receiver) = mpsc::channel();
    std::thread::spawn(move || {
        let mut lines = BufReader::new(stdout).lines();
        while let Some(Ok(line)) = lines.next() {
            if let Some(url) = line.trim().strip_prefix("evojump listening on ") {
                let _ = sender.send(url.to_string());
            }
        }
    });
    let url = receiver
        .recv_timeout(Duration::from_secs(30))
        .expect("the server printed \"evojump listening on http://ADDR\" within 30 s");
    (Process(child), url)
}

fn agent() -> ureq::Agent {
    ureq::Agent::config_builder()
        .http_status_as_error(false)
        .build()
        .into()
}

/// GET a URL: status, headers we care about, body text.
fn fetch(url: &str) -> (u16, ureq::http::HeaderMap, String) {
    let mut response = agent()
        .get(url)
        .call()
        .unwrap_or_else(|e| panic!("GET {url}: {e}"));
    let status = response.status().as_u16();
    let headers = response.headers().clone();
    let body = response.body_mut().read_to_string().expect("body text");
    (status, headers, body)
}

fn get_json(url: &str) -> Value {
    let (status, _, body) = fetch(url);
    assert_eq!(status, 200, "GET {url}: {body}");
    serde_json::from_str(&body).expect("JSON body")
}

fn submit(url: &str, spec: &Value) -> i64 {
    let mut response = agent()
        .post(&format!("{url}/jobs"))
        .header("Authorization", &format!("Bearer {TOKEN}"))
        .send_json(spec)
        .expect("POST /jobs");
    let body: Value = response.body_mut().read_json().expect("JSON body");
    assert_eq!(response.status().as_u16(), 201, "POST /jobs: {body}");
    body["id"].as_i64().expect("job id")
}

fn wait_done(url: &str, id: i64) {
    let started = Instant::now();
    loop {
        let job = get_json(&format!("{url}/jobs/{id}"));
        match job["status"].as_str() {
            Some("done") => return,
            Some("queued" | "running") => {}
            other => panic!("job {id} ended as {other:?}: {job}"),
        }
        assert!(
            started.elapsed() < Duration::from_secs(180),
            "job {id} not done after 180 s"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

fn header<'a>(headers: &'a ureq::http::HeaderMap, name: &str) -> &'a str {
    headers
        .get(name)
        .and_then(|v| v.to_str().ok())
        .unwrap_or("")
}

// ---- a minimal WebSocket client (RFC 6455), enough for the DevTools protocol ---------------

struct WebSocket {
    stream: TcpStream,
}

impl WebSocket {
    fn connect(url: &str) -> WebSocket {
        let rest = url.strip_prefix("ws://").expect("a ws:// URL");
        let (host, path) = rest.split_at(rest.find('/').expect("a path"));
        let mut stream = TcpStream::connect(host).expect("connect to Chromium");
        stream
            .set_read_timeout(Some(Duration::from_secs(90)))
            .expect("read timeout");
        let request = format!(
            "GET {path} HTTP/1.1\r\nHost: {host}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\
             Sec-WebSocket-Key: ZXZvanVtcC1kYXNoYm9hcmQ=\r\nSec-WebSocket-Version: 13\r\n\r\n"
        );
        stream.write_all(request.as_bytes()).expect("handshake");
        let mut head = Vec::new();
        let mut byte = [0u8; 1];
        while !head.ends_with(b"\r\n\r\n") {
            stream.read_exact(&mut byte).expect("handshake answer");
            head.push(byte[0]);
        }
        let head = String::from_utf8_lossy(&head);
        assert!(
            head.starts_with("HTTP/1.1 101"),
            "handshake refused: {head}"
        );
        WebSocket { stream }
    }

    fn send_frame(&mut self, opcode: u8, payload: &[u8]) {
        let mut frame = vec![0x80 | opcode];
        let length = payload.len();
        if length < 126 {
            frame.push(0x80 | length as u8);
        } else if length < 65536 {
            frame.push(0x80 | 126);
            frame.extend_from_slice(&(length as u16).to_be_bytes());
        } else {
            frame.push(0x80 | 127);
            frame.extend_from_slice(&(length as u64).to_be_bytes());
        }
        let mask = [0x5a, 0x17, 0xc3, 0x81];
        frame.extend_from_slice(&mask);
        frame.extend(payload.iter().enumerate().map(|(i, b)| b ^ mask[i % 4]));
        self.stream.write_all(&frame).expect("send a frame");
    }

    fn send(&mut self, text: &str) {
        self.send_frame(0x1, text.as_bytes());
    }

    /// The next text message (pings answered, fragments joined).
    fn receive(&mut self) -> String {
        let mut message = Vec::new();
        loop {
            let mut head = [0u8; 2];
            self.stream.read_exact(&mut head).expect("read a frame");
            let fin = head[0] & 0x80 != 0;
            let opcode = head[0] & 0x0f;
            let mut length = u64::from(head[1] & 0x7f);
            if length == 126 {
                let mut extended = [0u8; 2];
                self.stream.read_exact(&mut extended).expect("length");
                length = u64::from(u16::from_be_bytes(extended));
            } else if length == 127 {
                let mut extended = [0u8; 8];
                self.stream.read_exact(&mut extended).expect("length");
                length = u64::from_be_bytes(extended);
            }
            let mut payload = vec![0u8; length as usize];
            self.stream.read_exact(&mut payload).expect("payload");
            match opcode {
                0x9 => self.send_frame(0xa, &payload),
                0xa => {}
                0x8 => panic!("Chromium closed the DevTools connection"),
                _ => {
                    message.extend_from_slice(&payload);
                    if fin {
                        return String::from_utf8(message).expect("UTF-8 message");
                    }
                }
            }
        }
    }
}

fn base64_decode(text: &str) -> Vec<u8> {
    let value = |c: u8| match c {
        b'A'..=b'Z' => Some(c - b'A'),
        b'a'..=b'z' => Some(c - b'a' + 26),
        b'0'..=b'9' => Some(c - b'0' + 52),
        b'+' => Some(62),
        b'/' => Some(63),
        _ => None,
    };
    let mut out = Vec::with_capacity(text.len() * 3 / 4);
    let (mut buffer, mut bits) = (0u32, 0);
    for sextet in text.bytes().filter_map(value) {
        buffer = (buffer << 6) | u32::from(sextet);
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((buffer >> bits) as u8);
        }
    }
    out
}

// ---- the browser -----------------------------------------------------------------------------

/// Headless Chromium with one page, driven over the DevTools protocol.
struct Browser {
    socket: WebSocket,
    next_id: u64,
    /// Script errors, console errors, CSP violations seen so far.
    problems: Vec<String>,
    _process: Process,
    _profile: tempfile::TempDir,
}

impl Browser {
    fn launch() -> Browser {
        let profile = tempfile::tempdir().expect("profile dir");
        let child = Command::new(CHROMIUM)
            .args([
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--disable-quic",
                "--no-first-run",
                "--no-default-browser-check",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--disable-extensions",
                "--disable-default-apps",
                "--mute-audio",
                "--hide-scrollbars",
                "--window-size=1400,1000",
                "--remote-debugging-port=0",
            ])
            .arg(format!("--user-data-dir={}", profile.path().display()))
            .arg("about:blank")
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("start chromium");
        let process = Process(child);
        let port_file = profile.path().join("DevToolsActivePort");
        let started = Instant::now();
        let port = loop {
            if let Ok(text) = std::fs::read_to_string(&port_file)
                && let Some(port) = text
                    .lines()
                    .next()
                    .and_then(|l| l.trim().parse::<u16>().ok())
            {
                break port;
            }
            assert!(
                started.elapsed() < Duration::from_secs(60),
                "Chromium wrote no DevToolsActivePort within 60 s"
            );
            std::thread::sleep(Duration::from_millis(100));
        };
        let targets = loop {
            let list = get_json(&format!("http://127.0.0.1:{port}/json/list"));
            let pages: Vec<Value> = list
                .as_array()
                .into_iter()
                .flatten()
                .filter(|t| t["type"] == "page")
                .cloned()
                .collect();
            if !pages.is_empty() {
                break pages;
            }
            assert!(
                started.elapsed() < Duration::from_secs(60),
                "no page target"
            );
            std::thread::sleep(Duration::from_millis(100));
        };
        let socket_url = targets[0]["webSocketDebuggerUrl"]
            .as_str()
            .expect("webSocketDebuggerUrl")
            .to_string();
        let mut browser = Browser {
            socket: WebSocket::connect(&socket_url),
            next_id: 0,
            problems: Vec::new(),
            _process: process,
            _profile: profile,
        };
        browser.call("Runtime.enable", json!({}));
        browser.call("Log.enable", json!({}));
        browser.call("Page.enable", json!({}));
        browser.call(
            "Emulation.setDeviceMetricsOverride",
            json!({"width": 1400, "height": 1000, "deviceScaleFactor": 1, "mobile": false}),
        );
        browser
    }

    fn note_event(&mut self, event: &Value) {
        let params = &event["params"];
        match event["method"].as_str() {
            Some("Runtime.exceptionThrown") => self.problems.push(format!(
                "exception: {}",
                params["exceptionDetails"]["exception"]["description"]
                    .as_str()
                    .or(params["exceptionDetails"]["text"].as_str())
                    .unwrap_or("?")
            )),
            Some("Runtime.consoleAPICalled")
                if matches!(params["type"].as_str(), Some("error" | "assert")) =>
            {
                self.problems
                    .push(format!("console.error: {}", params["args"]))
            }
            // Failed requests are logged by the network source: the form test makes two on
            // purpose (401, 422); everything else (CSP violations above all) is a problem.
            Some("Log.entryAdded")
                if params["entry"]["level"] == "error"
                    && params["entry"]["source"] != "network" =>
            {
                self.problems.push(format!(
                    "log: {}",
                    params["entry"]["text"].as_str().unwrap_or("?")
                ))
            }
            _ => {}
        }
    }

    fn call(&mut self, method: &str, params: Value) -> Value {
        self.next_id += 1;
        let id = self.next_id;
        self.socket
            .send(&json!({"id": id, "method": method, "params": params}).to_string());
        loop {
            let message: Value =
                serde_json::from_str(&self.socket.receive()).expect("DevTools JSON");
            if message["id"] == id {
                if let Some(error) = message.get("error") {
                    panic!("{method} failed: {error}");
                }
                return message["result"].clone();
            }
            if message.get("method").is_some() {
                self.note_event(&message);
            }
        }
    }

    /// Evaluate JavaScript in the page (promises awaited) and return its value.
    fn eval(&mut self, expression: &str) -> Value {
        let result = self.call(
            "Runtime.evaluate",
            json!({"expression": expression, "returnByValue": true, "awaitPromise": true}),
        );
        if let Some(details) = result.get("exceptionDetails") {
            panic!("evaluating {expression:?} threw: {details}");
        }
        result["result"]["value"].clone()
    }

    fn wait_for(&mut self, condition: &str, what: &str) {
        let started = Instant::now();
        loop {
            if self.eval(&format!("Boolean({condition})")) == json!(true) {
                return;
            }
            if started.elapsed() > Duration::from_secs(30) {
                let status = self.eval(
                    "JSON.stringify(Object.assign({}, document.getElementById('status')?.dataset))",
                );
                panic!(
                    "timed out waiting for {what} ({condition}); status {status}; problems {:?}",
                    self.problems
                );
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// Wait until the dashboard says `page` is ready and every chart on it has drawn.
    fn wait_page(&mut self, page: &str) {
        let condition = format!(
            "(() => {{ const s = document.getElementById('status'); return s && s.dataset.page === '{page}' \
             && s.dataset.ready === '1' && [...document.querySelectorAll('figure[data-chart]')]\
             .every(f => f.dataset.rendered === '1'); }})()"
        );
        self.wait_for(&condition, &format!("the {page} page"));
        let error = self.eval("document.getElementById('status').dataset.error || ''");
        assert_eq!(error, json!(""), "the {page} page reported an error");
    }

    fn navigate(&mut self, url: &str) {
        self.call("Page.navigate", json!({"url": url}));
    }

    /// Click the centre of the element `selector` with the mouse, as a person would.
    fn click(&mut self, selector: &str) {
        let rect = self.eval(&format!(
            "(() => {{ const e = document.querySelector({selector:?}); if (!e) return null; \
             e.scrollIntoView({{block: 'center'}}); const r = e.getBoundingClientRect(); \
             return [r.x + r.width / 2, r.y + r.height / 2]; }})()"
        ));
        let (x, y) = match rect.as_array() {
            Some(xy) => (xy[0].as_f64().unwrap_or(0.0), xy[1].as_f64().unwrap_or(0.0)),
            None => panic!("nothing to click at {selector}"),
        };
        for kind in ["mousePressed", "mouseReleased"] {
            self.call(
                "Input.dispatchMouseEvent",
                json!({"type": kind, "x": x, "y": y, "button": "left", "clickCount": 1}),
            );
        }
    }

    /// Replace the text of the input `selector` by typing.
    fn type_into(&mut self, selector: &str, text: &str) {
        self.eval(&format!(
            "(() => {{ const e = document.querySelector({selector:?}); e.focus(); e.value = ''; }})()"
        ));
        self.call("Input.insertText", json!({"text": text}));
    }

    /// A full-page PNG under target/screenshots/.
    fn screenshot(&mut self, name: &str) -> PathBuf {
        self.eval("window.scrollTo(0, 0)");
        let metrics = self.call("Page.getLayoutMetrics", json!({}));
        let width = metrics["cssContentSize"]["width"]
            .as_f64()
            .unwrap_or(1400.0);
        let height = metrics["cssContentSize"]["height"]
            .as_f64()
            .unwrap_or(1000.0)
            .min(6000.0);
        let shot = self.call(
            "Page.captureScreenshot",
            json!({"format": "png", "captureBeyondViewport": true,
                   "clip": {"x": 0, "y": 0, "width": width, "height": height, "scale": 1}}),
        );
        let png = base64_decode(shot["data"].as_str().expect("screenshot data"));
        assert!(png.starts_with(b"\x89PNG"), "the screenshot is not a PNG");
        let path = screenshots_dir().join(name);
        std::fs::write(&path, png).expect("write the screenshot");
        path
    }

    /// What every chart on the page drew.
    fn charts(&mut self) -> Vec<Value> {
        let value = self.eval(
            "[...document.querySelectorAll('figure.chart')].map(f => ({key: f.dataset.chart, \
             ink: Number(f.dataset.ink), points: Number(f.dataset.points), series: Number(f.dataset.series), \
             canvas: !!f.querySelector('canvas'), title: f.querySelector('h3').textContent, \
             legend: f.querySelector('.u-legend') ? f.querySelector('.u-legend').innerText : ''}))",
        );
        value.as_array().cloned().unwrap_or_default()
    }
}

/// Check that the charts `keys` are on the page, drew coloured pixels, and hold data.
fn assert_charts_drawn(charts: &[Value], keys: &[&str]) {
    for key in keys {
        let chart = charts
            .iter()
            .find(|c| c["key"] == *key)
            .unwrap_or_else(|| panic!("no chart {key:?} among {charts:?}"));
        assert_eq!(chart["canvas"], json!(true), "chart {key} has no canvas");
        assert!(
            chart["ink"].as_f64().unwrap_or(0.0) > 300.0,
            "chart {key} drew almost nothing: {chart}"
        );
        assert!(
            chart["points"].as_f64().unwrap_or(0.0) > 5.0,
            "chart {key} has no data: {chart}"
        );
    }
}

fn legend_of<'a>(charts: &'a [Value], key: &str) -> &'a str {
    charts
        .iter()
        .find(|c| c["key"] == key)
        .and_then(|c| c["legend"].as_str())
        .unwrap_or("")
}

fn text_of(browser: &mut Browser, selector: &str) -> String {
    browser
        .eval(&format!(
            "document.querySelector({selector:?}) ? document.querySelector({selector:?}).textContent : null"
        ))
        .as_str()
        .unwrap_or_else(|| panic!("no element {selector}"))
        .to_string()
}

#[test]
fn the_dashboard_renders_every_page_and_clicks_through_in_headless_chromium() {
    if !Path::new(CHROMIUM).exists() {
        skip::skipped(
            "chromium",
            "the dashboard browser test",
            &format!("{CHROMIUM} is missing (apt-get install chromium)"),
        );
        return;
    }
    let dir = tempfile::tempdir().expect("temp dir");
    let (_server, url) = serve(dir.path());

    // The page and its assets: types, caching, no shadowed API routes.
    let (status, headers, page) = fetch(&format!("{url}/"));
    assert_eq!(status, 200);
    assert!(header(&headers, "content-type").starts_with("text/html"));
    assert_eq!(header(&headers, "cache-control"), "no-cache");
    assert!(header(&headers, "content-security-policy").contains("script-src 'self'"));
    let script = page
        .split("src=\"")
        .skip(1)
        .filter_map(|rest| rest.split('"').next())
        .find(|src| src.starts_with("/assets/app.js?v="))
        .expect("index.html loads /assets/app.js?v=…")
        .to_string();
    let (status, headers, body) = fetch(&format!("{url}{script}"));
    assert_eq!(status, 200);
    assert!(header(&headers, "content-type").starts_with("text/javascript"));
    assert!(header(&headers, "cache-control").contains("immutable"));
    assert!(body.contains("parseRoute"));
    let (status, headers, _) = fetch(&format!("{url}/assets/vendor/uPlot.min.css"));
    assert_eq!(status, 200);
    assert!(header(&headers, "content-type").starts_with("text/css"));
    assert!(header(&headers, "cache-control").contains("max-age"));
    let (status, _, body) = fetch(&format!("{url}/assets/nope.js"));
    assert_eq!(status, 404);
    let error: Value = serde_json::from_str(&body).expect("a JSON error");
    assert_eq!(error["error"]["code"], "not_found", "{error}");
    let jobs = get_json(&format!("{url}/jobs"));
    assert_eq!(jobs["total"], 0, "GET /jobs is still the API");

    // Two small finished jobs.
    let small = json!({"population": 20, "generations": 15});
    let crouch = submit(
        &url,
        &json!({"preset": "crouch", "name": HOSTILE_NAME, "trials": 3, "seed": 11, "ga": small}),
    );
    let profile = submit(
        &url,
        &json!({"preset": "profile1", "name": "profile1 small", "trials": 3, "seed": 12, "ga": small}),
    );
    wait_done(&url, crouch);
    wait_done(&url, profile);
    let crouch_best = get_json(&format!("{url}/jobs/{crouch}/best"));
    let profile_best = get_json(&format!("{url}/jobs/{profile}/best"));
    let crouch_height = crouch_best["best"]["height"].as_f64().expect("height");
    let profile_height = profile_best["best"]["height"].as_f64().expect("height");

    let mut browser = Browser::launch();

    // ---- the job list ----
    browser.navigate(&format!("{url}/#/"));
    browser.wait_page("jobs");
    browser.wait_for(
        "document.querySelectorAll('[data-table=jobs] tbody tr[data-job]').length === 2",
        "two job rows",
    );
    let names = browser.eval(
        "[...document.querySelectorAll('[data-table=jobs] a.job-name')].map(a => a.textContent)",
    );
    assert!(
        names
            .as_array()
            .is_some_and(|n| n.contains(&json!(HOSTILE_NAME))),
        "the hostile name is shown as text: {names}"
    );
    assert_eq!(
        browser.eval("document.querySelectorAll('main img').length + (window.__pwned ? 100 : 0)"),
        json!(0),
        "a job name became markup"
    );
    let progress = browser.eval(
        "[...document.querySelectorAll('[data-table=jobs] [role=progressbar]')].map(p => p.getAttribute('aria-valuenow'))",
    );
    assert_eq!(
        progress,
        json!(["100", "100"]),
        "both jobs show a full progress bar"
    );
    for (id, height) in [(crouch, crouch_height), (profile, profile_height)] {
        let shown = text_of(
            &mut browser,
            &format!("tr[data-job='{id}'] td[data-best-height]"),
        );
        assert_eq!(shown, format!("{height:.4}"), "best height of job {id}");
        let row = text_of(&mut browser, &format!("tr[data-job='{id}']"));
        assert!(
            row.contains("45/45 gen"),
            "progress text of job {id}: {row}"
        );
        assert!(row.contains("done"), "status of job {id}: {row}");
    }
    browser.screenshot("01-jobs.png");

    // ---- the submit form: no token, then a bad value, then a good job ----
    browser.type_into("[data-form=submit] input[name=population]", "1");
    browser.click("[data-form=submit] button[type=submit]");
    browser.wait_for("document.querySelector('.form-error')", "the 401 message");
    let message = text_of(&mut browser, ".form-error");
    assert!(
        message.contains("Authorization: Bearer"),
        "401 message: {message}"
    );
    browser.type_into("#token-input", TOKEN);
    browser.click("#token-save");
    browser.wait_for(
        "document.getElementById('token-state').textContent === 'token set'",
        "the token saved",
    );
    browser.click("[data-form=submit] button[type=submit]");
    browser.wait_for(
        "document.querySelector('.form-error[data-field=\"ga.population\"]')",
        "the 422 message",
    );
    let message = text_of(&mut browser, ".form-error");
    assert!(
        message.contains("ga.population") && message.contains("got 1"),
        "the API's message is shown: {message}"
    );
    assert_eq!(
        browser.eval("document.querySelector('[data-form=submit] input[name=population]').classList.contains('invalid')"),
        json!(true),
        "the population field is marked"
    );
    browser.screenshot("02-jobs-form-error.png");
    browser.type_into("[data-form=submit] input[name=population]", "12");
    browser.type_into("[data-form=submit] input[name=generations]", "4");
    browser.type_into("[data-form=submit] input[name=trials]", "1");
    browser.type_into("[data-form=submit] input[name=name]", "from the form");
    browser.eval(
        "(() => { const s = document.querySelector('[data-form=submit] select[name=model]'); \
         s.value = 'as_printed'; s.dispatchEvent(new Event('change')); })()",
    );
    browser.click("[data-form=submit] button[type=submit]");
    browser.wait_for(
        "document.querySelector('[data-submitted]')",
        "the job submitted",
    );
    let submitted: i64 = text_of(&mut browser, "[data-submitted] a")
        .trim_start_matches("job #")
        .parse()
        .expect("the new job's id");
    let job = get_json(&format!("{url}/jobs/{submitted}"));
    assert_eq!(job["name"], "from the form");
    assert_eq!(job["population"], 12);
    assert_eq!(job["spec"]["problem"]["model"], "as_printed", "{job}");

    // ---- click through to the crouch job ----
    browser.click(&format!("a.job-name[href='#/jobs/{crouch}']"));
    browser.wait_page("job");
    let charts = browser.charts();
    assert_charts_drawn(&charts, &["convergence", "mean-fitness", "diversity"]);
    assert!(legend_of(&charts, "convergence").contains("median of 3 trials"));
    assert!(legend_of(&charts, "diversity").contains("γ_min"));
    assert_eq!(
        charts
            .iter()
            .find(|c| c["key"] == "diversity")
            .expect("diversity")["series"],
        json!(7),
        "3 trials + q1 + q3 + median + γ_min"
    );
    assert_eq!(text_of(&mut browser, "h1.job-title"), HOSTILE_NAME);
    assert_eq!(
        text_of(&mut browser, "strong[data-best-height]"),
        format!("{crouch_height:.4} m")
    );
    let genes = browser.eval(
        "[...document.querySelectorAll('[data-table=genome] tbody tr')].map(tr => [...tr.cells].map(c => c.textContent))",
    );
    let genes = genes.as_array().cloned().unwrap_or_default();
    for (name, unit) in [("y_b0", "m"), ("i_h0", "A"), ("i_k0", "A")] {
        let row = genes
            .iter()
            .find(|row| row[0] == name)
            .unwrap_or_else(|| panic!("no gene {name} in {genes:?}"));
        assert_eq!(row[3], unit, "unit of {name}");
        assert!(
            row[4].as_str().is_some_and(|r| r.starts_with('[')),
            "range of {name}: {row}"
        );
    }
    // Sort the trials by best height, highest first.
    let heights: Vec<(u64, f64)> = (0..3)
        .map(|t| {
            let trial = get_json(&format!("{url}/jobs/{crouch}/trials/{t}"));
            (t, trial["best"]["height"].as_f64().expect("trial height"))
        })
        .collect();
    browser.click("[data-table=trials] button[data-sort=height]");
    browser.wait_for(
        "document.querySelector('[data-table=trials]').dataset.sortKey === 'height'",
        "sorted by height",
    );
    let order = browser.eval(
        "[...document.querySelectorAll('[data-table=trials] tbody tr')].map(tr => Number(tr.dataset.row))",
    );
    let mut expected = heights.clone();
    expected.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    let expected: Vec<u64> = expected.iter().map(|(t, _)| *t).collect();
    assert_eq!(
        order,
        json!(expected),
        "trials sorted by best height, highest first"
    );
    browser.screenshot("03-job.png");

    // ---- a trial and its jump ----
    let link = format!("#/jobs/{crouch}/trials/1");
    assert_eq!(
        browser.eval("document.querySelector('a[data-trial-link=\"1\"]').getAttribute('href')"),
        json!(link)
    );
    browser.click("a[data-trial-link='1']");
    browser.wait_page("trial");
    assert_eq!(
        browser.eval("location.hash"),
        json!(link),
        "the click opened the trial"
    );
    let charts = browser.charts();
    assert_charts_drawn(
        &charts,
        &[
            "trial-fitness",
            "trial-diversity",
            "jump-height",
            "jump-spring",
            "jump-currents",
            "jump-forces",
        ],
    );
    assert!(legend_of(&charts, "jump-height").contains("y_b (m)"));
    assert!(legend_of(&charts, "jump-currents").contains("hip commanded"));
    assert!(legend_of(&charts, "jump-currents").contains("knee realised"));
    assert!(legend_of(&charts, "jump-forces").contains("+μ·f_y"));
    assert!(legend_of(&charts, "trial-diversity").contains("γ_min"));
    let trial_height = heights[1].1;
    assert_eq!(
        text_of(&mut browser, "strong[data-best-height]"),
        format!("{trial_height:.4} m")
    );
    let evaluation = text_of(&mut browser, "[data-table=evaluation]");
    assert!(
        evaluation.contains(&format!("{trial_height:.4} m")),
        "{evaluation}"
    );
    // The stick figure: a leg with numbers in it, and a player that moves it.
    let leg = browser.eval(
        "(() => { const svg = document.querySelector('svg.leg'); const t = svg.querySelector('line.thigh'); \
         const s = svg.querySelector('line.shank'); return {frames: Number(svg.dataset.frames), \
         thigh: ['x1','y1','x2','y2'].map(a => Number(t.getAttribute(a))), \
         shank: ['x1','y1','x2','y2'].map(a => Number(s.getAttribute(a))), \
         ghosts: svg.querySelectorAll('.ghost').length, body: !!svg.querySelector('rect.body'), \
         rail: !!svg.querySelector('line.rail'), readout: document.querySelector('.readout').textContent}; })()",
    );
    assert!(leg["frames"].as_u64().unwrap_or(0) > 20, "{leg}");
    assert!(leg["ghosts"].as_u64().unwrap_or(0) >= 6, "{leg}");
    assert_eq!(leg["body"], json!(true));
    assert_eq!(leg["rail"], json!(true));
    let thigh = leg["thigh"].as_array().expect("thigh");
    assert!(
        thigh.iter().all(|v| v.as_f64().is_some_and(f64::is_finite)),
        "{leg}"
    );
    let length = |line: &Value| {
        let v: Vec<f64> = line
            .as_array()
            .expect("line")
            .iter()
            .map(|x| x.as_f64().unwrap_or(f64::NAN))
            .collect();
        ((v[2] - v[0]).powi(2) + (v[3] - v[1]).powi(2)).sqrt()
    };
    let (thigh_px, shank_px) = (length(&leg["thigh"]), length(&leg["shank"]));
    assert!(
        thigh_px > 20.0 && (thigh_px - shank_px).abs() < 0.5,
        "thigh and shank are equal links: {leg}"
    );
    assert!(
        leg["readout"]
            .as_str()
            .is_some_and(|r| r.starts_with("t = 0.0000 s")),
        "{leg}"
    );
    browser.click("button.play");
    browser.wait_for(
        "Number(document.querySelector('svg.leg').dataset.frame) > 3",
        "the animation playing",
    );
    browser.click("button.play");
    assert_eq!(
        text_of(&mut browser, "button.play"),
        "▶ Play",
        "the player paused"
    );
    browser.eval(
        "(() => { const s = document.querySelector('.time-slider'); s.value = '12'; \
         s.dispatchEvent(new Event('input')); })()",
    );
    let readout = text_of(&mut browser, ".readout");
    assert!(
        readout.starts_with("t = 0.0060 s") && readout.contains("stance"),
        "the slider moved to sample 12 (t = 12 × 5 × 0.1 ms): {readout}"
    );
    browser.screenshot("04-trial.png");

    // ---- the job's best jump ----
    browser.click(&format!("a.button[href='#/jobs/{crouch}/best']"));
    browser.wait_page("best");
    let charts = browser.charts();
    assert_charts_drawn(
        &charts,
        &["jump-height", "jump-spring", "jump-currents", "jump-forces"],
    );
    assert_eq!(
        text_of(&mut browser, "strong[data-best-height]"),
        format!("{crouch_height:.4} m")
    );
    browser.eval(
        "(() => { const s = document.querySelector('.time-slider'); s.value = s.max; \
         s.dispatchEvent(new Event('input')); })()",
    );
    let readout = text_of(&mut browser, ".readout");
    assert!(
        readout.contains("flight"),
        "the slider reaches the flight: {readout}"
    );
    browser.screenshot("05-best.png");

    // ---- compare the two jobs, picked on the job list ----
    browser.click("a[data-nav=jobs]");
    browser.wait_page("jobs");
    browser.click(&format!("tr[data-job='{crouch}'] input[type=checkbox]"));
    browser.click(&format!("tr[data-job='{profile}'] input[type=checkbox]"));
    browser.click("button[data-action=compare]");
    browser.wait_page("compare");
    let (low, high) = (crouch.min(profile), crouch.max(profile));
    assert_eq!(
        browser.eval("location.hash"),
        json!(format!("#/compare?jobs={low},{high}"))
    );
    let charts = browser.charts();
    assert_charts_drawn(&charts, &["compare-convergence"]);
    let legend = legend_of(&charts, "compare-convergence");
    assert!(
        legend.contains("profile1 small") && legend.contains("<img src=x"),
        "{legend}"
    );
    let comparison = get_json(&format!("{url}/compare?jobs={low},{high}"));
    for job in comparison["jobs"].as_array().expect("jobs") {
        let id = job["id"].as_i64().expect("id");
        let row = text_of(
            &mut browser,
            &format!("[data-table=compare] tr[data-job='{id}']"),
        );
        let median = job["stats"]["median"].as_f64().expect("median");
        let iqr = job["stats"]["iqr"].as_f64().expect("iqr");
        assert!(
            row.contains(&format!("{median:.4}")),
            "median of {id}: {row}"
        );
        assert!(row.contains(&format!("{iqr:.4}")), "IQR of {id}: {row}");
        assert!(row.contains('3'), "trial count of {id}: {row}");
    }
    let p_value = comparison["pairs"][0]["mann_whitney"]["p_value"]
        .as_f64()
        .expect("p value");
    let shown = browser.eval("Number(document.querySelector('[data-p-value]').dataset.pValue)");
    assert!(
        shown.as_f64().is_some_and(|p| (p - p_value).abs() < 1e-12),
        "p shown {shown}, API {p_value}"
    );
    let dots =
        browser.eval("document.querySelectorAll('[data-chart=trial-bests] circle.dot').length");
    assert_eq!(dots, json!(6), "one dot per trial best");
    browser.screenshot("06-compare.png");

    // ---- live updates: a long job's page grows while it runs, then Cancel stops it ----
    let long = submit(
        &url,
        &json!({"preset": "profile1", "name": "long", "trials": 2, "seed": 13,
                "ga": {"population": 500, "generations": 10000}}),
    );
    browser.navigate(&format!("{url}/#/jobs/{long}"));
    browser.wait_page("job");
    let points = "Number(document.querySelector('[data-chart=convergence]').dataset.points)";
    let first = browser.eval(points).as_f64().unwrap_or(0.0);
    browser.wait_for(
        &format!("{points} > {first} + 10"),
        "new generations drawn while the job runs",
    );
    browser.screenshot("07-job-running.png");
    browser.eval("window.confirm = () => true");
    browser.click("button.danger");
    browser.wait_for(
        "document.querySelector('.job-header .badge').textContent === 'cancelled'",
        "the job shown as cancelled",
    );
    assert_eq!(
        get_json(&format!("{url}/jobs/{long}"))["status"],
        "cancelled"
    );

    assert!(
        browser.problems.is_empty(),
        "the browser reported problems: {:#?}",
        browser.problems
    );
}

/// A Pareto job's page shows its merged front as a scatter (a circle per point, coloured by
/// trial, the front as a line) and the hypervolume per generation; clicking a point opens
/// its jump view with its energies and battery.
#[test]
fn a_pareto_job_shows_its_front_and_a_point_opens_its_jump() {
    if !Path::new(CHROMIUM).exists() {
        skip::skipped(
            "chromium",
            "the Pareto dashboard test",
            &format!("{CHROMIUM} is missing (apt-get install chromium)"),
        );
        return;
    }
    let dir = tempfile::tempdir().expect("temp dir");
    let (_server, url) = serve(dir.path());
    let id = submit(
        &url,
        &json!({"preset": "profile1", "name": "front", "trials": 3, "seed": 21,
                "ga": {"population": 40, "generations": 25}, "objective": {"kind": "pareto"}}),
    );
    wait_done(&url, id);
    let front = get_json(&format!("{url}/jobs/{id}/pareto"));
    let points = front["points"].as_array().expect("points").len();
    assert!(points > 5, "{front}");

    let mut browser = Browser::launch();
    browser.navigate(&format!("{url}/#/jobs/{id}"));
    browser.wait_page("job");
    browser.wait_for(
        &format!("document.querySelectorAll('svg.pareto [data-pareto-point]').length === {points}"),
        "every front point drawn",
    );
    assert_eq!(
        browser.eval("!!document.querySelector('svg.pareto path.front-line')"),
        json!(true),
        "the merged front is drawn as a line"
    );
    let colours = browser.eval(
        "new Set([...document.querySelectorAll('svg.pareto circle')].map(c => c.getAttribute('fill'))).size",
    );
    assert!(
        colours.as_u64().unwrap_or(0) >= 2,
        "coloured by trial: {colours}"
    );
    let charts = browser.charts();
    assert_charts_drawn(&charts, &["hypervolume", "convergence"]);
    browser.screenshot("08-pareto-job.png");

    let last = points - 1;
    browser.click(&format!("svg.pareto [data-pareto-point='{last}'] circle"));
    browser.wait_page("paretoPoint");
    browser.wait_for(
        "document.querySelector('[data-table=evaluation]')",
        "the jump view",
    );
    let charts = browser.charts();
    assert_charts_drawn(
        &charts,
        &["jump-height", "jump-spring", "jump-currents", "jump-forces"],
    );
    let table = text_of(&mut browser, "[data-table=evaluation]");
    let energy = front["points"][last]["evaluation"]["energy_elec"]
        .as_f64()
        .expect("energy");
    assert!(
        table.contains(&format!("{energy:.2} J")) && table.contains("battery"),
        "the jump view shows the point's energy and battery: {table}"
    );
    browser.screenshot("09-pareto-point.png");
    assert!(
        browser.problems.is_empty(),
        "the browser reported problems: {:#?}",
        browser.problems
    );
}
