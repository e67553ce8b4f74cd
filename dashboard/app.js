// evojump dashboard — the router, the token box and the job list with its submit form.
//
// Routes (hash-based, so the server serves one page):
//   #/                       jobs: list, progress, submit form
//   #/jobs/{id}              one job: convergence, diversity, best genome, trials
//   #/jobs/{id}/best         the jump of the job's best genome
//   #/jobs/{id}/trials/{t}   one trial: its history and the jump of its best genome
//   #/compare?jobs=1,2       several jobs side by side
//
// #status carries data-page and data-ready="1" once a page has drawn what it loaded; tests
// wait for it.
"use strict";

(function () {
  const EJ = window.EJ;
  const { h } = EJ;
  EJ.pages = EJ.pages || {};

  const PRESETS = [
    ["crouch", "Table III, Eq. 14 — [y_b0, i_h0, i_k0]: no current profile, slip ignored"],
    ["profile1", "Table IV, Eq. 15 — one current step per motor, slip ignored"],
    ["profile1-noslip", "Section IV, eliminating slip — φ2 plus the foot position x_f0, slip enforced"],
    ["profile4-noslip", "four current steps per motor, slip enforced"],
    ["actuator", "Tables V–VI, Eq. 16 — hip SEA or not, gear ratios, spring stiffnesses; full current"],
  ];

  // ---- page lifecycle ----------------------------------------------------------------------

  const statusElement = () => document.getElementById("status");
  let current = null;

  function makeContext(name) {
    const timers = new Set();
    const keyed = new Map();
    const context = {
      name,
      active: true,
      ready() {
        if (!context.active) return;
        // Charts measure themselves shortly after drawing: wait for that before saying ready.
        setTimeout(() => {
          if (context.active) statusElement().dataset.ready = "1";
        }, 120);
      },
      failed(error) {
        if (!context.active) return;
        statusElement().dataset.error = error && error.message ? error.message : String(error);
      },
      /** Run `task` in `ms`; a `key` keeps one timer per key (a new one replaces the old). */
      later(task, ms, key) {
        if (key && keyed.has(key)) {
          clearTimeout(keyed.get(key));
          timers.delete(keyed.get(key));
        }
        const timer = setTimeout(() => {
          timers.delete(timer);
          if (key && keyed.get(key) === timer) keyed.delete(key);
          if (context.active) task();
        }, ms);
        timers.add(timer);
        if (key) keyed.set(key, timer);
      },
      stop() {
        context.active = false;
        for (const timer of timers) clearTimeout(timer);
        timers.clear();
        keyed.clear();
      },
    };
    return context;
  }

  function parseRoute(hash) {
    const text = (hash || "").replace(/^#/, "") || "/";
    const [path, query] = text.split("?");
    const params = new URLSearchParams(query || "");
    const parts = path.split("/").filter(Boolean);
    const id = (value) => (/^\d{1,15}$/.test(value || "") ? Number(value) : null);
    if (parts.length === 0) return { page: "jobs", params };
    if (parts[0] === "jobs" && parts.length === 2 && id(parts[1]) !== null) return { page: "job", id: id(parts[1]), params };
    if (parts[0] === "jobs" && parts.length === 3 && parts[2] === "best" && id(parts[1]) !== null) return { page: "best", id: id(parts[1]), params };
    if (parts[0] === "jobs" && parts.length === 4 && parts[2] === "pareto" && id(parts[1]) !== null && id(parts[3]) !== null) {
      return { page: "paretoPoint", id: id(parts[1]), index: id(parts[3]), params };
    }
    if (parts[0] === "jobs" && parts.length === 4 && parts[2] === "trials" && id(parts[1]) !== null && id(parts[3]) !== null) {
      return { page: "trial", id: id(parts[1]), trial: id(parts[3]), params };
    }
    if (parts[0] === "compare" && parts.length === 1) return { page: "compare", params };
    return { page: "missing", path, params };
  }
  EJ.parseRoute = parseRoute;

  function route() {
    if (current) {
      current.context.stop();
      try {
        if (current.view && current.view.destroy) current.view.destroy();
      } catch (error) {
        console.warn("destroying the page failed", error);
      }
    }
    const main = document.getElementById("main");
    main.replaceChildren();
    const target = parseRoute(window.location.hash);
    const status = statusElement();
    status.dataset.page = target.page;
    status.dataset.ready = "0";
    delete status.dataset.error;
    for (const link of document.querySelectorAll("[data-nav]")) {
      link.classList.toggle("active", link.dataset.nav === (target.page === "compare" ? "compare" : "jobs"));
    }
    document.title = "evojump";
    const context = makeContext(target.page);
    const page = EJ.pages[target.page] || EJ.pages.missing;
    let view = null;
    try {
      view = page(main, target, context);
    } catch (error) {
      console.error(error);
      main.appendChild(EJ.errorBox(error));
      context.failed(error);
    }
    current = { context, view };
    window.scrollTo(0, 0);
  }

  /** A box saying what went wrong. */
  EJ.errorBox = function errorBox(error) {
    const message = error && error.message ? error.message : String(error);
    return h("div", { class: "error-box", role: "alert" }, h("strong", {}, "Could not load this page. "), message);
  };

  EJ.pages.missing = function missing(main, target, context) {
    main.appendChild(h("section", { class: "card" }, h("h1", {}, "Nothing here"),
      h("p", {}, "No page at ", h("code", {}, `#/${target.path || ""}`), ". ", h("a", { href: "#/" }, "Back to the jobs"), ".")));
    context.ready();
    return null;
  };

  // ---- the token box -----------------------------------------------------------------------

  function setupToken() {
    const form = document.getElementById("token-form");
    const input = document.getElementById("token-input");
    const state = document.getElementById("token-state");
    const show = () => (state.textContent = EJ.token.get() ? "token set" : "no token");
    input.value = EJ.token.get();
    show();
    form.addEventListener("submit", (event) => {
      event.preventDefault();
      EJ.token.set(input.value.trim());
      show();
    });
  }

  // ---- the job list ------------------------------------------------------------------------

  const heights = new Map(); // job id → {height, fitness, final}

  async function bestHeights(jobs) {
    const wanted = jobs.filter((job) => job.best_fitness !== null && !(heights.has(job.id) && heights.get(job.id).final));
    await EJ.mapLimit(wanted, 4, async (job) => {
      try {
        const view = await EJ.api.get(`/jobs/${job.id}/best`);
        if (view.best) heights.set(job.id, { height: view.best.height, fitness: view.best.fitness, final: EJ.isFinished(view.status) });
      } catch (error) {
        console.warn(`best of job ${job.id}`, error);
      }
    });
  }

  function problemCell(job) {
    return h("td", { class: "problem" },
      EJ.presetPill(job),
      h("div", { class: "summary muted" }, EJ.summaryAfterPreset(job)));
  }

  EJ.pages.jobs = function jobsPage(main, target, context) {
    const selected = new Set();
    let statusFilter = target.params.get("status") || "";
    let offset = 0;
    const limit = 50;

    const tableBody = h("tbody");
    const countText = h("span", { class: "muted" });
    const compareButton = h("button", { type: "button", class: "primary", "data-action": "compare", disabled: true, onclick: () => {
      window.location.hash = `#/compare?jobs=${[...selected].sort((a, b) => a - b).join(",")}`;
    } }, "Compare selected");
    const filter = h("select", { "aria-label": "status filter", onchange: () => {
      statusFilter = filter.value;
      offset = 0;
      load();
    } }, ["", "queued", "running", "done", "cancelled", "failed"].map((s) => h("option", { value: s, selected: s === statusFilter }, s || "all statuses")));
    const previous = h("button", { type: "button", onclick: () => { offset = Math.max(0, offset - limit); load(); } }, "← newer");
    const next = h("button", { type: "button", onclick: () => { offset += limit; load(); } }, "older →");
    const loadError = h("div");

    const updateCompare = () => {
      compareButton.disabled = selected.size < 2;
      compareButton.textContent = selected.size ? `Compare selected (${selected.size})` : "Compare selected";
    };

    function row(job) {
      const progress = job.progress;
      const height = heights.get(job.id);
      const eta = progress.eta_s !== null && !EJ.isFinished(job.status) ? ` · ${EJ.duration(progress.eta_s)} left` : "";
      const label = `${EJ.int(progress.generations_done)}/${EJ.int(progress.generations_total)} gen · ${progress.trials_done}/${job.trials} trials${eta}`;
      const checkbox = h("input", { type: "checkbox", "aria-label": `select job ${job.id} for comparison`, checked: selected.has(job.id), onchange: () => {
        if (checkbox.checked) selected.add(job.id);
        else selected.delete(job.id);
        updateCompare();
      } });
      return h("tr", { "data-job": String(job.id) },
        h("td", {}, checkbox),
        h("td", { class: "num" }, h("a", { href: `#/jobs/${job.id}` }, `#${job.id}`)),
        h("td", { class: "name" }, h("a", { href: `#/jobs/${job.id}`, class: "job-name" }, job.name)),
        problemCell(job),
        h("td", {}, EJ.badge(job.status), job.error ? h("div", { class: "muted small" }, job.error) : null),
        h("td", { class: "progress-cell" }, EJ.progressBar(progress.fraction, label)),
        h("td", { class: "num mono", "data-best-height": height ? String(height.height) : "" },
          height ? EJ.num(height.height, 4) : job.best_fitness === null ? "—" : "…"),
        h("td", { class: "mono small when" }, EJ.timeLines(job.created_at)),
        h("td", { class: "mono small when" }, EJ.timeLines(job.finished_at)));
    }

    let firstLoad = true;
    let sequence = 0;
    async function load() {
      if (!context.active) return;
      const mine = ++sequence;
      try {
        const query = new URLSearchParams({ limit: String(limit), offset: String(offset) });
        if (statusFilter) query.set("status", statusFilter);
        const list = await EJ.api.get(`/jobs?${query}`);
        await bestHeights(list.jobs);
        if (!context.active || mine !== sequence) return;
        EJ.replace(loadError);
        EJ.replace(tableBody, list.jobs.length
          ? list.jobs.map(row)
          : h("tr", {}, h("td", { colspan: "9", class: "empty" }, statusFilter ? `No ${statusFilter} jobs.` : "No jobs yet: submit one with the form.")));
        countText.textContent = `${list.total} job${list.total === 1 ? "" : "s"}${list.total > limit ? `, ${offset + 1}–${Math.min(offset + limit, list.total)} shown` : ""}`;
        previous.disabled = offset === 0;
        next.disabled = offset + limit >= list.total;
        const active = list.jobs.some((job) => !EJ.isFinished(job.status));
        context.later(load, active ? 2000 : 10000, "poll");
        if (firstLoad) {
          firstLoad = false;
          context.ready();
        }
      } catch (error) {
        if (mine !== sequence) return;
        EJ.replace(loadError, EJ.errorBox(error));
        context.later(load, 5000, "poll");
        if (firstLoad) {
          firstLoad = false;
          context.failed(error);
          context.ready();
        }
      }
    }

    const table = h("table", { class: "data jobs", "data-table": "jobs" },
      h("thead", {}, h("tr", {},
        h("th", { scope: "col" }, h("span", { class: "sr-only" }, "select")),
        h("th", { scope: "col" }, "id"), h("th", { scope: "col" }, "name"), h("th", { scope: "col" }, "preset / problem"),
        h("th", { scope: "col" }, "status"), h("th", { scope: "col" }, "progress"), h("th", { scope: "col", class: "num wrap" }, "best height (m)"),
        h("th", { scope: "col" }, "created"), h("th", { scope: "col" }, "finished"))),
      tableBody);

    main.appendChild(h("div", { class: "jobs-layout" },
      h("section", { class: "card" },
        h("div", { class: "toolbar" }, h("h1", {}, "Jobs"), countText, h("span", { class: "spacer" }), filter, compareButton),
        loadError,
        h("div", { class: "table-wrap" }, table),
        h("div", { class: "pager" }, previous, next)),
      submitForm(() => load())));
    updateCompare();
    load();
    return null;
  };

  // ---- the submit form ---------------------------------------------------------------------

  function submitForm(onSubmitted) {
    const field = (label, input, hint) => h("label", { class: "field" }, h("span", { class: "label" }, label), input, hint ? h("span", { class: "hint muted" }, hint) : null);
    const presetHint = h("span", { class: "hint muted" });
    const inputs = {
      preset: h("select", { name: "preset" }, PRESETS.map(([name]) => h("option", { value: name }, name))),
      name: h("input", { name: "name", type: "text", maxlength: "200", placeholder: "default: the preset's name" }),
      trials: h("input", { name: "trials", type: "number", inputmode: "numeric", placeholder: "30" }),
      seed: h("input", { name: "seed", type: "number", inputmode: "numeric", placeholder: "random" }),
      population: h("input", { name: "population", type: "number", inputmode: "numeric", placeholder: "150" }),
      generations: h("input", { name: "generations", type: "number", inputmode: "numeric", placeholder: "200" }),
      model: h("select", { name: "model" }, h("option", { value: "" }, "preset's"), h("option", { value: "default" }, "default"), h("option", { value: "as_printed" }, "as_printed")),
      slip: h("select", { name: "slip" }, h("option", { value: "" }, "preset's"), h("option", { value: "true" }, "enforced (f1)"), h("option", { value: "false" }, "ignored")),
      robot: h("textarea", { name: "robot", rows: "4", class: "mono", spellcheck: "false", placeholder: "{\"m_b\": 6, \"l_s\": 0.16}  — empty: the prototype (evojump robot prints every field)" }),
      robotFile: h("input", { name: "robot-file", type: "file", accept: "application/json,.json" }),
    };
    const fieldInputs = {
      preset: inputs.preset, name: inputs.name, trials: inputs.trials, seed: inputs.seed,
      "ga.population": inputs.population, "ga.generations": inputs.generations,
      "problem.model": inputs.model, "problem.enforce_slip": inputs.slip, robot: inputs.robot,
    };
    inputs.robotFile.addEventListener("change", async () => {
      const file = inputs.robotFile.files && inputs.robotFile.files[0];
      if (file) inputs.robot.value = await file.text();
    });
    const showPreset = () => (presetHint.textContent = (PRESETS.find(([name]) => name === inputs.preset.value) || ["", ""])[1]);
    inputs.preset.addEventListener("change", showPreset);
    showPreset();
    const message = h("div", { class: "form-message", "aria-live": "polite" });
    const button = h("button", { type: "submit", class: "primary" }, "Submit job");

    const form = h("form", { class: "card submit", novalidate: true, "data-form": "submit" },
      h("h2", {}, "Submit a job"),
      h("label", { class: "field" }, h("span", { class: "label" }, "preset"), inputs.preset, presetHint),
      field("name", inputs.name),
      h("div", { class: "row" }, field("trials", inputs.trials), field("seed", inputs.seed)),
      h("div", { class: "row" }, field("population S", inputs.population), field("generations N", inputs.generations)),
      h("div", { class: "row" }, field("model variant", inputs.model), field("slip", inputs.slip)),
      field("robot (JSON, any subset of its fields)", inputs.robot),
      field("… or load a robot JSON file", inputs.robotFile),
      h("div", { class: "actions" }, button),
      message,
      h("p", { class: "muted small" }, "Empty fields take the preset's or the paper's values (30 trials × 200 generations × 150). Writes send the token set at the top right."));

    const number = (input) => (input.value.trim() === "" ? undefined : Number(input.value));
    form.addEventListener("submit", async (event) => {
      event.preventDefault();
      for (const input of Object.values(inputs)) input.classList.remove("invalid");
      const body = { preset: inputs.preset.value };
      if (inputs.name.value.trim()) body.name = inputs.name.value;
      if (number(inputs.trials) !== undefined) body.trials = number(inputs.trials);
      if (number(inputs.seed) !== undefined) body.seed = number(inputs.seed);
      const ga = {};
      if (number(inputs.population) !== undefined) ga.population = number(inputs.population);
      if (number(inputs.generations) !== undefined) ga.generations = number(inputs.generations);
      if (Object.keys(ga).length) body.ga = ga;
      const problem = {};
      if (inputs.model.value) problem.model = inputs.model.value;
      if (inputs.slip.value) problem.enforce_slip = inputs.slip.value === "true";
      if (Object.keys(problem).length) body.problem = problem;
      if (inputs.robot.value.trim()) {
        try {
          body.robot = JSON.parse(inputs.robot.value);
        } catch (error) {
          inputs.robot.classList.add("invalid");
          EJ.replace(message, h("div", { class: "form-error", role: "alert", "data-field": "robot" },
            h("strong", {}, "Rejected: "), `robot: not JSON (${error.message})`));
          return;
        }
      }
      button.disabled = true;
      EJ.replace(message, h("span", { class: "muted" }, "Submitting…"));
      try {
        const job = await EJ.api.post("/jobs", body);
        EJ.replace(message, h("div", { class: "ok", "data-submitted": String(job.id) }, "Submitted ",
          h("a", { href: `#/jobs/${job.id}` }, `job #${job.id}`), ` (${job.name}).`));
        onSubmitted(job);
      } catch (error) {
        const input = !error.field ? null
          : fieldInputs[error.field] || (error.field.startsWith("robot") ? inputs.robot : null);
        if (input) input.classList.add("invalid");
        EJ.replace(message, h("div", { class: "form-error", role: "alert", "data-code": error.code || "", "data-field": error.field || "" },
          h("strong", {}, error.status === 401 ? "Not allowed: " : "Rejected: "), error.message,
          error.field && !error.message.includes(error.field) ? h("span", { class: "muted" }, ` (field ${error.field})`) : null,
          error.status === 401 ? h("div", { class: "muted small" }, "Set the server's token in the box at the top right.") : null));
      } finally {
        button.disabled = false;
      }
    });
    return form;
  }

  window.addEventListener("hashchange", route);
  document.addEventListener("DOMContentLoaded", () => {
    setupToken();
    route();
  });
})();
