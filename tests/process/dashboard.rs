//! The dashboard as a person uses it, in headless Chromium over the DevTools protocol
//! (`support::devtools`): one `evojump serve` (with a write token) holding three small
//! finished jobs — a crouch job with a hostile name, a profile1 job and a Pareto job — and one
//! browser, both started once for all the tests here; each test is one page. On every page a
//! test checks that the charts drew (coloured pixels on their canvases, SVG elements), that
//! labels and numbers match the API, that a hostile job name shows as text, and that the
//! browser reported no problem. Screenshots go to `target/screenshots/`.
//!
//! The tests take the browser in turn (a mutex) and each starts from a freshly loaded page.
//! Without `/usr/bin/chromium` a browser test says "SKIPPED [chromium]" (and `.ci/run`, which
//! installs Debian's `chromium`, fails when it was skipped there).

use std::path::Path;
use std::sync::{Mutex, MutexGuard, OnceLock, PoisonError};
use std::time::Duration;

use serde_json::{Value, json};

use crate::support::devtools::{Browser, CHROMIUM, screenshots_dir};
use crate::support::process::{self, Process, fetch, get_json, submit, wait_done};
use crate::support::skip;

const TOKEN: &str = "dashboard-test-token";
/// A job name that would run script if the page ever used it as HTML.
const HOSTILE_NAME: &str = "crouch <img src=x onerror=\"window.__pwned=1\"> & \"friends\"";

// ---- the shared fixture -----------------------------------------------------------------------

/// The server and its finished jobs.
struct Dashboard {
    url: String,
    /// `GET /jobs` before any job was submitted.
    jobs_at_start: Value,
    crouch: i64,
    profile: i64,
    pareto: i64,
    crouch_height: f64,
    profile_height: f64,
    server: Mutex<Process>,
    dir: tempfile::TempDir,
}

static DASHBOARD: OnceLock<Dashboard> = OnceLock::new();
static BROWSER: OnceLock<Mutex<Browser>> = OnceLock::new();

impl Dashboard {
    fn start() -> Dashboard {
        let dir = tempfile::tempdir().expect("temp dir");
        let log = std::fs::File::create(screenshots_dir().join("server.log")).expect("server log");
        let database = format!("sqlite://{}", dir.path().join("db").display());
        let (server, url) = process::serve(
            &["--workers", "2", "--database", &database, "--token", TOKEN],
            log,
        );
        let jobs_at_start = get_json(&format!("{url}/jobs"));
        let small = json!({"population": 20, "generations": 15});
        let crouch = submit(
            &url,
            &json!({"preset": "crouch", "name": HOSTILE_NAME, "trials": 3, "seed": 11, "ga": small}),
            Some(TOKEN),
        );
        let profile = submit(
            &url,
            &json!({"preset": "profile1", "name": "profile1 small", "trials": 3, "seed": 12, "ga": small}),
            Some(TOKEN),
        );
        let pareto = submit(
            &url,
            &json!({"preset": "profile1", "name": "front", "trials": 3, "seed": 21,
                    "ga": {"population": 40, "generations": 25}, "objective": {"kind": "pareto"}}),
            Some(TOKEN),
        );
        let limit = Duration::from_secs(180);
        let height = |best: Value| best["best"]["height"].as_f64().expect("height");
        let crouch_height = height(wait_done(&url, crouch, limit));
        let profile_height = height(wait_done(&url, profile, limit));
        wait_done(&url, pareto, limit);
        Dashboard {
            url,
            jobs_at_start,
            crouch,
            profile,
            pareto,
            crouch_height,
            profile_height,
            server: Mutex::new(server),
            dir,
        }
    }
}

/// Statics are never dropped: at exit, kill the browser and the server and remove their
/// directories.
extern "C" fn shut_down() {
    if let Some(browser) = BROWSER.get() {
        browser
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .close();
    }
    if let Some(dashboard) = DASHBOARD.get() {
        dashboard
            .server
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .kill();
        let _ = std::fs::remove_dir_all(dashboard.dir.path());
    }
}

/// The server with its jobs, started by the first test that asks.
fn dashboard() -> &'static Dashboard {
    DASHBOARD.get_or_init(|| {
        // SAFETY: `shut_down` is an `extern "C"` function that does not unwind.
        unsafe { libc::atexit(shut_down) };
        Dashboard::start()
    })
}

/// The server and the browser for `test`, the browser's problems cleared; `None` (said
/// "SKIPPED [chromium]") without Chromium.
fn with_browser(test: &str) -> Option<(&'static Dashboard, MutexGuard<'static, Browser>)> {
    if !Path::new(CHROMIUM).exists() {
        skip::skipped(
            "chromium",
            &format!("the dashboard test {test}"),
            &format!("{CHROMIUM} is missing (apt-get install chromium)"),
        );
        return None;
    }
    let dashboard = dashboard();
    let mut browser = BROWSER
        .get_or_init(|| Mutex::new(Browser::launch()))
        .lock()
        .unwrap_or_else(PoisonError::into_inner);
    browser.problems.clear();
    Some((dashboard, browser))
}

/// Run `check` with the server and the browser (its problems cleared), then check the
/// browser reported no problem; without Chromium, say "SKIPPED [chromium]" for `test`.
fn on_a_page(test: &str, check: impl FnOnce(&Dashboard, &mut Browser)) {
    let Some((dashboard, mut browser)) = with_browser(test) else {
        return;
    };
    check(dashboard, &mut browser);
    assert_no_problems(&browser);
}

/// Load `url` afresh (not as a jump within the page) and wait for the dashboard's `page`.
fn open(browser: &mut Browser, url: &str, page: &str) {
    browser.navigate("about:blank");
    browser.wait_for("location.href === 'about:blank'", "a blank page");
    browser.navigate(url);
    browser.wait_page(page);
}

/// Save `token` in the token box at the top right (empty: no token).
fn save_token(browser: &mut Browser, token: &str) {
    browser.type_into("#token-input", token);
    browser.click("#token-save");
    let state = if token.is_empty() {
        "no token"
    } else {
        "token set"
    };
    browser.wait_for(
        &format!("document.getElementById('token-state').textContent === '{state}'"),
        "the token saved",
    );
}

/// Cancels the job (through the API) when dropped, so that a failed test leaves no long job
/// taking the server's workers.
struct CancelOnDrop<'a>(&'a str, i64);

impl Drop for CancelOnDrop<'_> {
    fn drop(&mut self) {
        let CancelOnDrop(url, id) = *self;
        let _ = ureq::post(&format!("{url}/jobs/{id}/cancel"))
            .header("Authorization", &format!("Bearer {TOKEN}"))
            .header("Content-Type", "application/json")
            .send("");
    }
}

fn assert_no_problems(browser: &Browser) {
    assert!(
        browser.problems.is_empty(),
        "the browser reported problems: {:#?}",
        browser.problems
    );
}

// ---- what the dashboard's pages say about themselves ----------------------------------------

/// The dashboard's own signals: `#status` says which page is ready, each chart's figure what
/// it drew.
trait DashboardPage {
    fn wait_page(&mut self, page: &str);
    fn charts(&mut self) -> Vec<Value>;
}

impl DashboardPage for Browser {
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

fn header<'a>(headers: &'a ureq::http::HeaderMap, name: &str) -> &'a str {
    headers
        .get(name)
        .and_then(|v| v.to_str().ok())
        .unwrap_or("")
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

/// The page and its assets: types, caching, no shadowed API routes. Needs no browser.
#[test]
fn the_page_and_its_assets_are_served_with_their_types_and_caching() {
    let dashboard = dashboard();
    let url = &dashboard.url;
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
    assert_eq!(
        dashboard.jobs_at_start["total"], 0,
        "GET /jobs is still the API"
    );
    let jobs = get_json(&format!("{url}/jobs"));
    assert!(
        jobs["total"].as_u64().is_some(),
        "GET /jobs is still the API"
    );
}

/// The job list: every job a row, names as text, progress, status and best height.
#[test]
fn the_job_list_shows_every_job_with_its_progress_and_best_height() {
    on_a_page(
        "the_job_list_shows_every_job_with_its_progress_and_best_height",
        |dashboard, browser| {
            let url = &dashboard.url;
            let crouch = dashboard.crouch;
            let profile = dashboard.profile;
            let crouch_height = dashboard.crouch_height;
            let profile_height = dashboard.profile_height;
            let total = get_json(&format!("{url}/jobs"))["total"].clone();
            open(browser, &format!("{url}/#/"), "jobs");
            browser.wait_for(
            &format!(
                "document.querySelectorAll('[data-table=jobs] tbody tr[data-job]').length === {total}"
            ),
            "a row for every job",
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
                browser.eval(
                    "document.querySelectorAll('main img').length + (window.__pwned ? 100 : 0)"
                ),
                json!(0),
                "a job name became markup"
            );
            for (id, height) in [(crouch, crouch_height), (profile, profile_height)] {
                let progress = browser.eval(&format!(
                "document.querySelector(\"tr[data-job='{id}'] [role=progressbar]\").getAttribute('aria-valuenow')"
            ));
                assert_eq!(progress, json!("100"), "job {id} shows a full progress bar");
                let shown = text_of(
                    browser,
                    &format!("tr[data-job='{id}'] td[data-best-height]"),
                );
                assert_eq!(shown, format!("{height:.4}"), "best height of job {id}");
                let row = text_of(browser, &format!("tr[data-job='{id}']"));
                assert!(
                    row.contains("45/45 gen"),
                    "progress text of job {id}: {row}"
                );
                assert!(row.contains("done"), "status of job {id}: {row}");
            }
            browser.screenshot("01-jobs.png");
        },
    );
}

/// The submit form: no token, then a bad value, then a good job.
#[test]
fn the_submit_form_asks_for_the_token_marks_a_bad_field_then_submits() {
    on_a_page(
        "the_submit_form_asks_for_the_token_marks_a_bad_field_then_submits",
        |dashboard, browser| {
            let url = &dashboard.url;
            open(browser, &format!("{url}/#/"), "jobs");
            save_token(browser, "");
            browser.type_into("[data-form=submit] input[name=population]", "1");
            browser.click("[data-form=submit] button[type=submit]");
            browser.wait_for("document.querySelector('.form-error')", "the 401 message");
            let message = text_of(browser, ".form-error");
            assert!(
                message.contains("Authorization: Bearer"),
                "401 message: {message}"
            );
            save_token(browser, TOKEN);
            browser.click("[data-form=submit] button[type=submit]");
            browser.wait_for(
                "document.querySelector('.form-error[data-field=\"ga.population\"]')",
                "the 422 message",
            );
            let message = text_of(browser, ".form-error");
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
            let submitted: i64 = text_of(browser, "[data-submitted] a")
                .trim_start_matches("job #")
                .parse()
                .expect("the new job's id");
            let job = get_json(&format!("{url}/jobs/{submitted}"));
            assert_eq!(job["name"], "from the form");
            assert_eq!(job["population"], 12);
            assert_eq!(job["spec"]["problem"]["model"], "as_printed", "{job}");
        },
    );
}

/// A click through from the job list to the crouch job: its charts, its best genome with
/// units and ranges, its trials sorted by best height.
#[test]
fn a_job_page_draws_its_charts_and_sorts_its_trials() {
    on_a_page(
        "a_job_page_draws_its_charts_and_sorts_its_trials",
        |dashboard, browser| {
            let url = &dashboard.url;
            let crouch = dashboard.crouch;
            let crouch_height = dashboard.crouch_height;
            open(browser, &format!("{url}/#/"), "jobs");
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
            assert_eq!(text_of(browser, "h1.job-title"), HOSTILE_NAME);
            assert_eq!(
                text_of(browser, "strong[data-best-height]"),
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
        },
    );
}

/// A trial and its jump: the charts, the stick figure with its numbers, the player and the
/// slider.
#[test]
fn a_trial_page_draws_its_jump_and_plays_it() {
    on_a_page(
        "a_trial_page_draws_its_jump_and_plays_it",
        |dashboard, browser| {
            let url = &dashboard.url;
            let crouch = dashboard.crouch;
            open(browser, &format!("{url}/#/jobs/{crouch}"), "job");
            let link = format!("#/jobs/{crouch}/trials/1");
            assert_eq!(
                browser.eval(
                    "document.querySelector('a[data-trial-link=\"1\"]').getAttribute('href')"
                ),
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
            let trial_height = get_json(&format!("{url}/jobs/{crouch}/trials/1"))["best"]["height"]
                .as_f64()
                .expect("trial height");
            assert_eq!(
                text_of(browser, "strong[data-best-height]"),
                format!("{trial_height:.4} m")
            );
            let evaluation = text_of(browser, "[data-table=evaluation]");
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
                text_of(browser, "button.play"),
                "▶ Play",
                "the player paused"
            );
            browser.eval(
                "(() => { const s = document.querySelector('.time-slider'); s.value = '12'; \
             s.dispatchEvent(new Event('input')); })()",
            );
            let readout = text_of(browser, ".readout");
            assert!(
                readout.starts_with("t = 0.0060 s") && readout.contains("stance"),
                "the slider moved to sample 12 (t = 12 × 5 × 0.1 ms): {readout}"
            );
            browser.screenshot("04-trial.png");
        },
    );
}

/// The job's best jump, opened from a trial: its charts, its height, the slider reaching the
/// flight.
#[test]
fn the_best_jump_page_reaches_the_flight() {
    on_a_page(
        "the_best_jump_page_reaches_the_flight",
        |dashboard, browser| {
            let url = &dashboard.url;
            let crouch = dashboard.crouch;
            let crouch_height = dashboard.crouch_height;
            open(browser, &format!("{url}/#/jobs/{crouch}/trials/1"), "trial");
            browser.click(&format!("a.button[href='#/jobs/{crouch}/best']"));
            browser.wait_page("best");
            let charts = browser.charts();
            assert_charts_drawn(
                &charts,
                &["jump-height", "jump-spring", "jump-currents", "jump-forces"],
            );
            assert_eq!(
                text_of(browser, "strong[data-best-height]"),
                format!("{crouch_height:.4} m")
            );
            browser.eval(
                "(() => { const s = document.querySelector('.time-slider'); s.value = s.max; \
             s.dispatchEvent(new Event('input')); })()",
            );
            let readout = text_of(browser, ".readout");
            assert!(
                readout.contains("flight"),
                "the slider reaches the flight: {readout}"
            );
            browser.screenshot("05-best.png");
        },
    );
}

/// Two jobs picked on the job list and compared: the convergence chart, the statistics and
/// the p value of the API, a dot per trial best.
#[test]
fn the_compare_page_puts_two_jobs_picked_on_the_list_side_by_side() {
    on_a_page(
        "the_compare_page_puts_two_jobs_picked_on_the_list_side_by_side",
        |dashboard, browser| {
            let url = &dashboard.url;
            let crouch = dashboard.crouch;
            let profile = dashboard.profile;
            open(browser, &format!("{url}/#/jobs/{crouch}"), "job");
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
                    browser,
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
            let shown =
                browser.eval("Number(document.querySelector('[data-p-value]').dataset.pValue)");
            assert!(
                shown.as_f64().is_some_and(|p| (p - p_value).abs() < 1e-12),
                "p shown {shown}, API {p_value}"
            );
            let dots = browser
                .eval("document.querySelectorAll('[data-chart=trial-bests] circle.dot').length");
            assert_eq!(dots, json!(6), "one dot per trial best");
            browser.screenshot("06-compare.png");
        },
    );
}

/// Live updates: a long job's page grows while it runs, then Cancel stops it.
#[test]
fn a_running_jobs_page_grows_and_cancel_stops_it() {
    on_a_page(
        "a_running_jobs_page_grows_and_cancel_stops_it",
        |dashboard, browser| {
            let url = &dashboard.url;
            let long = submit(
                url,
                &json!({"preset": "profile1", "name": "long", "trials": 2, "seed": 13,
                    "ga": {"population": 500, "generations": 10000}}),
                Some(TOKEN),
            );
            let _stop = CancelOnDrop(url, long);
            open(browser, &format!("{url}/#/jobs/{long}"), "job");
            save_token(browser, TOKEN);
            let points =
                "Number(document.querySelector('[data-chart=convergence]').dataset.points)";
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
        },
    );
}

/// The Pareto job's merged front from the API (more than 5 points), and its page with every
/// point drawn.
fn open_the_front(dashboard: &Dashboard, browser: &mut Browser) -> (Value, usize) {
    let (url, id) = (&dashboard.url, dashboard.pareto);
    let front = get_json(&format!("{url}/jobs/{id}/pareto"));
    let points = front["points"].as_array().expect("points").len();
    assert!(points > 5, "{front}");
    open(browser, &format!("{url}/#/jobs/{id}"), "job");
    browser.wait_for(
        &format!("document.querySelectorAll('svg.pareto [data-pareto-point]').length === {points}"),
        "every front point drawn",
    );
    (front, points)
}

/// A Pareto job's page shows its merged front as a scatter (a circle per point, coloured by
/// trial, the front as a line) and the hypervolume per generation.
#[test]
fn a_pareto_job_shows_its_front_and_hypervolume() {
    on_a_page(
        "a_pareto_job_shows_its_front_and_hypervolume",
        |dashboard, browser| {
            open_the_front(dashboard, browser);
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
        },
    );
}

/// Clicking a point of a Pareto job's front opens its jump view with its energies and
/// battery.
#[test]
fn a_pareto_point_opens_its_jump_with_its_energy_and_battery() {
    on_a_page(
        "a_pareto_point_opens_its_jump_with_its_energy_and_battery",
        |dashboard, browser| {
            let (front, points) = open_the_front(dashboard, browser);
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
            let table = text_of(browser, "[data-table=evaluation]");
            let energy = front["points"][last]["evaluation"]["energy_elec"]
                .as_f64()
                .expect("energy");
            assert!(
                table.contains(&format!("{energy:.2} J")) && table.contains("battery"),
                "the jump view shows the point's energy and battery: {table}"
            );
            browser.screenshot("09-pareto-point.png");
        },
    );
}
