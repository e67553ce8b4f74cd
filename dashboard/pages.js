// evojump dashboard — the job, trial, best-jump and compare pages, and the pieces they share.
"use strict";

(function () {
  const EJ = window.EJ;
  const { h } = EJ;
  EJ.pages = EJ.pages || {};

  // ---- shared pieces -----------------------------------------------------------------------

  /** Digits that suit a value's size. */
  function smart(value) {
    if (value === null || value === undefined || !Number.isFinite(value)) return "—";
    if (Number.isInteger(value) && Math.abs(value) < 1e6) return String(value);
    const magnitude = Math.abs(value);
    if (magnitude >= 100) return value.toFixed(1);
    if (magnitude >= 10) return value.toFixed(2);
    if (magnitude >= 1) return value.toFixed(3);
    return value.toFixed(4);
  }
  EJ.smart = smart;

  /**
   * What a running job's page shows, and how fresh it is: the page reads every `seconds` s;
   * workers write their generations in groups (group commit), so what the database holds
   * lags the computation by up to their commit interval plus the write.
   */
  function refreshNote(seconds) {
    return h("p", { class: "muted small", "data-refresh-note": "" },
      `Refreshed every ${seconds} s while the job runs. Workers write generations in groups, so the progress, best and histories shown ` +
      "lag the computation by at most the workers' commit interval (--commit-interval, 500 ms by default) plus the write.");
  }

  /** The best genome: every parameter with its unit, range and where it sits in the range. */
  EJ.genomeTable = function genomeTable(genes) {
    const position = (gene) => {
      if (!gene.range) return h("span", { class: "muted" }, "fixed");
      const [low, high] = gene.range;
      const fraction = high > low ? (gene.value - low) / (high - low) : 0.5;
      const marker = h("span", { class: "range-marker" });
      marker.style.left = `${(Math.max(0, Math.min(1, fraction)) * 100).toFixed(1)}%`;
      const atEdge = fraction <= 0.005 || fraction >= 0.995;
      return h("span", { class: `range-bar${atEdge ? " at-edge" : ""}`, title: atEdge ? "at the edge of its range" : `${(fraction * 100).toFixed(0)} % of the range` }, marker);
    };
    return h("table", { class: "data genome", "data-table": "genome" },
      h("thead", {}, h("tr", {}, ["parameter", "meaning", "value", "unit", "range", "position in range"].map((label) => h("th", { scope: "col" }, label)))),
      h("tbody", {}, genes.map((gene) => h("tr", { "data-gene": gene.name, class: gene.range ? "" : "fixed" },
        h("td", { class: "mono" }, EJ.symbol(gene.name)),
        h("td", { class: "muted" }, EJ.geneMeaning(gene.name)),
        h("td", { class: "num mono" }, smart(gene.value)),
        h("td", {}, gene.unit || "—"),
        h("td", { class: "mono" }, gene.range ? `[${smart(gene.range[0])}, ${smart(gene.range[1])}]` : "fixed"),
        h("td", {}, position(gene))))));
  };

  /**
   * A table whose columns sort when their header is clicked. `columns`: [{key, label, value(row),
   * cell(row), numeric}]. Returns {element, update(rows)}; the sort survives updates.
   */
  EJ.sortableTable = function sortableTable(name, columns, rowKey, initial) {
    let rows = [];
    let sort = Object.assign({ key: columns[0].key, direction: 1 }, initial || {});
    const body = h("tbody");
    const headers = columns.map((column) => {
      const button = h("button", { type: "button", class: "sort", "data-sort": column.key, onclick: () => {
        sort = sort.key === column.key ? { key: column.key, direction: -sort.direction } : { key: column.key, direction: column.numeric ? -1 : 1 };
        render();
      } }, column.label);
      return h("th", { scope: "col", class: column.numeric ? "num" : "" }, button);
    });
    const table = h("table", { class: "data sortable", "data-table": name }, h("thead", {}, h("tr", {}, headers)), body);
    function render() {
      const column = columns.find((c) => c.key === sort.key) || columns[0];
      const sorted = rows.slice().sort((a, b) => {
        const va = column.value(a), vb = column.value(b);
        if (va === vb) return rowKey(a) - rowKey(b);
        if (va === null || va === undefined) return 1;
        if (vb === null || vb === undefined) return -1;
        return (va < vb ? -1 : 1) * sort.direction;
      });
      headers.forEach((th, i) => {
        const key = columns[i].key;
        th.setAttribute("aria-sort", key === sort.key ? (sort.direction > 0 ? "ascending" : "descending") : "none");
      });
      table.dataset.sortKey = sort.key;
      table.dataset.sortDirection = sort.direction > 0 ? "ascending" : "descending";
      EJ.replace(body, sorted.map((row) => h("tr", { "data-row": String(rowKey(row)) }, columns.map((c) => h("td", { class: c.numeric ? "num mono" : "" }, c.cell(row))))));
    }
    return {
      element: table,
      update(next) {
        rows = next;
        render();
      },
    };
  };

  function breadcrumb(...items) {
    const parts = [];
    items.forEach((item, i) => {
      if (i) parts.push(h("span", { class: "sep" }, "›"));
      parts.push(item[1] ? h("a", { href: item[1] }, item[0]) : h("span", {}, item[0]));
    });
    return h("nav", { class: "breadcrumb", "aria-label": "breadcrumb" }, parts);
  }

  function keyValues(pairs) {
    return h("dl", { class: "facts" }, pairs.filter(Boolean).map(([k, v]) => h("div", {}, h("dt", {}, k), h("dd", {}, v))));
  }

  /** All generation rows of a trial, fetched incrementally with `?after=`. */
  class TrialHistory {
    constructor(jobId, trial) {
      this.jobId = jobId;
      this.trial = trial;
      this.generations = [];
      this.detail = null;
    }
    last() {
      return this.generations.length ? this.generations[this.generations.length - 1].generation : null;
    }
    async fetch() {
      const after = this.last();
      const detail = await EJ.api.get(`/jobs/${this.jobId}/trials/${this.trial}${after === null ? "" : `?after=${after}`}`);
      for (const row of detail.generations) {
        // Two overlapping polls may bring the same rows: keep each generation once.
        const last = this.last();
        if (last === null || row.generation > last) this.generations.push(row);
      }
      this.detail = detail;
      return detail;
    }
    complete() {
      return this.detail && this.detail.trial.status !== "running" && this.detail.trial.status !== "pending" && this.detail.trial.generations_done === this.generations.length;
    }
  }

  /** Aligned columns over trials: x = generations, one column per trial, median/q1/q3. */
  function aggregate(histories, field) {
    let maxGeneration = -1;
    for (const history of histories) {
      const last = history.last();
      if (last !== null) maxGeneration = Math.max(maxGeneration, last);
    }
    const xs = [];
    for (let k = 0; k <= maxGeneration; k++) xs.push(k);
    const columns = histories.map((history) => {
      const column = xs.map(() => null);
      for (const row of history.generations) column[row.generation] = row[field];
      return column;
    });
    const median = [], q1 = [], q3 = [];
    xs.forEach((_, k) => {
      const q = EJ.quartiles(columns.map((column) => column[k]));
      median.push(q ? q.median : null);
      q1.push(q ? q.q1 : null);
      q3.push(q ? q.q3 : null);
    });
    return { xs, columns, median, q1, q3 };
  }

  /** Explore-mode share per generation over trials. */
  function exploreShare(histories, xs) {
    const explore = xs.map(() => 0), total = xs.map(() => 0);
    for (const history of histories) {
      for (const row of history.generations) {
        total[row.generation]++;
        if (row.mode === "explore") explore[row.generation]++;
      }
    }
    return { explore, total };
  }

  /** A chart of one quantity over trials: faint trials, the median bold with its IQR band. */
  function trialsChart(parent, key, title, yLabel, histories, field, color, extra) {
    const T = histories.length;
    const series = histories.map((history) => EJ.faintSeries(`trial ${history.trial}`, color));
    series.push(EJ.edgeSeries("q3", color), EJ.edgeSeries("q1", color), EJ.boldSeries(`median of ${T} trial${T === 1 ? "" : "s"}`, color));
    const extraSeries = (extra && extra.series) || [];
    series.push(...extraSeries);
    const build = () => {
      const a = aggregate(histories, field);
      const data = [a.xs, ...a.columns, a.q3, a.q1, a.median];
      for (const s of extraSeries) data.push(a.xs.map(() => s.constant));
      return { a, data };
    };
    const { data } = build();
    const chart = new EJ.Chart(parent, {
      key, title, note: extra && extra.note, xLabel: "generation k", xIntegers: true, yLabel, series, data,
      bands: [{ series: [T + 1, T + 2], fill: EJ.alpha(color, 0.18) }],
      hooks: extra && extra.hooks, height: (extra && extra.height) || 260,
    });
    chart.refresh = () => chart.setData(build().data);
    return chart;
  }

  // ---- the job page ------------------------------------------------------------------------

  /** A job's robot: what differs from the prototype first, every value on request. */
  function robotBlock(robot) {
    if (!robot) return null;
    const changed = robot.changed || [];
    const head = changed.length === 0
      ? h("p", { class: "robot-line" }, h("strong", {}, "Robot: "), "the prototype (Table I)")
      : h("div", { class: "robot-changed" },
        h("p", { class: "robot-line" }, h("strong", {}, "Robot: "), `custom — ${changed.length} field${changed.length === 1 ? "" : "s"} differ from the prototype`),
        h("table", { class: "robot-table" },
          h("thead", {}, h("tr", {}, h("th", {}, "field"), h("th", {}, "this job"), h("th", {}, "prototype"))),
          h("tbody", {}, ...changed.map((c) => h("tr", {}, h("td", { class: "mono" }, c.field), h("td", {}, smart(c.value)), h("td", { class: "muted" }, smart(c.prototype)))))));
    return h("div", { class: "robot" }, head,
      h("details", {}, h("summary", {}, "Every robot value"), h("pre", { class: "mono" }, JSON.stringify(robot.values, null, 2))));
  }

  EJ.pages.job = function jobPage(main, target, context) {
    const id = target.id;
    const views = [];
    const header = h("section", { class: "card job-header" }, h("p", { class: "muted" }, "Loading job…"));
    const chartsSection = h("section", { class: "card" }, h("h2", {}, "Convergence"));
    const chartGrid = h("div", { class: "chart-grid" });
    const chartWide = h("div", { class: "chart-wide" });
    chartsSection.append(chartWide, chartGrid);
    const bestSection = h("section", { class: "card" }, h("h2", {}, "Best genome"), h("p", { class: "muted" }, "No result yet."));
    const trialsSection = h("section", { class: "card" }, h("h2", {}, "Trials"));
    const paretoSection = h("section", { class: "card", "data-section": "pareto" });
    main.append(header, chartsSection, bestSection, trialsSection);
    let pareto = false;
    let paretoShown = null;

    let histories = null;
    let charts = null;
    let trialTable = null;
    let bestFitnessShown;
    let ready = false;
    let gammaMin = null;

    function renderHeader(job) {
      document.title = `evojump — ${job.name}`;
      const p = job.progress;
      const cancel = EJ.isFinished(job.status) ? null : h("button", { type: "button", class: "danger", onclick: async () => {
        if (!window.confirm(`Cancel job #${job.id}?`)) return;
        try {
          await EJ.api.post(`/jobs/${job.id}/cancel`);
          refresh();
        } catch (error) {
          window.alert(error.message);
        }
      } }, "Cancel job");
      const progressLabel = `${EJ.int(p.generations_done)}/${EJ.int(p.generations_total)} generations · ${p.trials_done}/${job.trials} trials done`;
      EJ.replace(header,
        breadcrumb(["Jobs", "#/"], [`#${job.id}`, null]),
        h("div", { class: "title-row" }, h("h1", { class: "job-title" }, job.name), EJ.badge(job.status), h("span", { class: "spacer" }),
          job.best_fitness !== null ? h("a", { class: "button", href: `#/jobs/${job.id}/best` }, "Best jump ▸") : null,
          h("a", { class: "button", href: `#/compare?jobs=${job.id}` }, "Compare…"),
          h("a", { class: "button", href: job.links.generations_csv, download: `job-${job.id}-generations.csv` }, "generations.csv"), cancel),
        h("p", { class: "summary" }, job.preset && job.name !== job.preset ? [h("span", { class: "preset" }, job.preset), " "] : null, EJ.summaryAfterPreset(job)),
        job.error ? h("div", { class: "error-box" }, job.error) : null,
        EJ.progressBar(p.fraction, progressLabel),
        EJ.isFinished(job.status) ? null : refreshNote(2),
        keyValues([
          ["trials × generations × population", `${job.trials} × ${job.generations} × ${job.population}`],
          ["seed", String(job.seed)],
          ["best fitness", EJ.num(job.best_fitness, 4)],
          ["evaluations", `${EJ.int(p.evaluations)}${p.evaluations_per_s ? ` (${EJ.int(p.evaluations_per_s)}/s)` : ""}`],
          p.eta_s !== null ? ["time left", EJ.duration(p.eta_s)] : null,
          ["created", EJ.time(job.created_at)],
          ["started", EJ.time(job.started_at)],
          ["finished", EJ.time(job.finished_at)],
        ]),
        robotBlock(job.robot),
        h("details", {}, h("summary", {}, "Full spec (resubmit it to repeat the job)"), h("pre", { class: "mono" }, JSON.stringify(job.spec, null, 2))));
    }

    function makeCharts(gamma) {
      const hypervolume = pareto ? trialsChart(chartWide, "hypervolume", "Hypervolume of each trial's front per generation", "hypervolume (m × cost unit)", histories, "hypervolume", EJ.palette[1],
        { note: "The area each trial's non-dominated set dominates up to the job's reference point; every trial faint, bold the median, band its IQR.", height: 300 }) : null;
      const convergence = trialsChart(chartWide, "convergence", "Best fitness per generation", "best fitness F", histories, "best_fitness", EJ.palette[0],
        { note: "Every trial faint; bold: the median over trials, band: its interquartile range (q1–q3).", height: 300 });
      const mean = trialsChart(chartGrid, "mean-fitness", "Mean fitness of the population", "mean fitness", histories, "mean_fitness", EJ.palette[2],
        { note: "Median over trials with its IQR band; trials faint." });
      const share = { xs: [], explore: [], total: [] };
      const diversity = trialsChart(chartGrid, "diversity", "Diversity γ(k)", "γ(k)", histories, "diversity", EJ.palette[4], {
        note: `Shaded: exploration mode (darker = more trials exploring); dashed: γ_min = ${EJ.num(gamma, 4)}.`,
        series: [Object.assign(EJ.dashedSeries(`γ_min = ${EJ.num(gamma, 4)}`, "#d62728"), { constant: gamma })],
        hooks: { drawClear: [EJ.shadeHook(() => EJ.exploreIntervals(share.xs, share.explore, share.total), "#ff7f0e")] },
      });
      const refreshShare = () => {
        const a = aggregate(histories, "diversity");
        const s = exploreShare(histories, a.xs);
        share.xs = a.xs;
        share.explore = s.explore;
        share.total = s.total;
      };
      refreshShare();
      diversity.refresh();
      const all = [convergence, mean, diversity, hypervolume].filter(Boolean);
      all.forEach((chart) => views.push(chart));
      return { all, refreshShare };
    }

    function renderBest(best, job) {
      if (!best || !best.best) return;
      const b = best.best;
      if (bestFitnessShown === b.fitness) return;
      bestFitnessShown = b.fitness;
      EJ.replace(bestSection,
        h("div", { class: "title-row" }, h("h2", {}, "Best genome"), h("span", { class: "spacer" }),
          h("a", { class: "button primary", href: `#/jobs/${job.id}/best` }, "Jump view of the best ▸")),
        h("p", {}, "Height ", h("strong", { class: "mono", "data-best-height": String(b.height) }, `${EJ.num(b.height, 4)} m`),
          `, fitness ${EJ.num(b.fitness, 4)}, a `, h("strong", { "data-best-mode": String(b.mode) }, b.mode), ` jump, found by `, h("a", { href: `#/jobs/${job.id}/trials/${b.trial}` }, `trial ${b.trial}`),
          ` in generation ${b.generation}.`),
        EJ.genomeTable(b.genome));
    }

    function renderTrials(job) {
      if (!trialTable) {
        trialTable = EJ.sortableTable("trials", [
          { key: "trial", label: "trial", numeric: true, value: (r) => r.trial.trial, cell: (r) => h("a", { href: `#/jobs/${id}/trials/${r.trial.trial}`, "data-trial-link": String(r.trial.trial) }, `trial ${r.trial.trial}`) },
          { key: "status", label: "status", value: (r) => r.trial.status, cell: (r) => h("span", {}, EJ.badge(r.trial.status), r.trial.error ? h("div", { class: "muted small", "data-trial-error": String(r.trial.trial) }, r.trial.error) : null) },
          { key: "height", label: "best height (m)", numeric: true, value: (r) => (r.best ? r.best.height : null), cell: (r) => (r.best ? EJ.num(r.best.height, 4) : "—") },
          { key: "mode", label: "mode", value: (r) => (r.best ? r.best.mode : null), cell: (r) => (r.best ? r.best.mode : "—") },
          { key: "fitness", label: "best fitness", numeric: true, value: (r) => r.trial.best_fitness, cell: (r) => EJ.num(r.trial.best_fitness, 4) },
          { key: "found", label: "generation found", numeric: true, value: (r) => r.trial.best_generation, cell: (r) => (r.trial.best_generation === null ? "—" : String(r.trial.best_generation)) },
          { key: "done", label: "generations", numeric: true, value: (r) => r.trial.generations_done, cell: (r) => `${r.trial.generations_done}/${job.generations}` },
          { key: "evaluations", label: "evaluations", numeric: true, value: (r) => r.trial.evaluations, cell: (r) => EJ.int(r.trial.evaluations) },
          { key: "attempts", label: "attempts", numeric: true, value: (r) => r.trial.attempts, cell: (r) => String(r.trial.attempts) },
          { key: "finished", label: "finished", value: (r) => r.trial.finished_at, cell: (r) => EJ.time(r.trial.finished_at) },
        ], (r) => r.trial.trial, { key: "trial", direction: 1 });
        trialsSection.append(h("p", { class: "muted small" }, "Click a column to sort; click a trial for its history and the jump of its best genome."), h("div", { class: "table-wrap" }, trialTable.element));
      }
      trialTable.update(histories.filter((history) => history.detail).map((history) => ({ trial: history.detail.trial, best: history.detail.best })));
    }

    async function refresh() {
      if (!context.active) return;
      try {
        const job = await EJ.api.get(`/jobs/${id}`);
        const list = await EJ.api.get(`/jobs/${id}/trials`);
        if (!histories) histories = list.trials.map((trial) => new TrialHistory(id, trial.trial));
        gammaMin = list.gamma_min;
        const byTrial = new Map(list.trials.map((trial) => [trial.trial, trial]));
        await EJ.mapLimit(histories, 4, async (history) => {
          const summary = byTrial.get(history.trial);
          const stale = !history.detail || !history.complete() || history.detail.trial.generations_done !== summary.generations_done || history.detail.trial.status !== summary.status;
          if (stale) await history.fetch();
        });
        const best = job.best_fitness === null ? null : await EJ.api.get(`/jobs/${id}/best`);
        pareto = Boolean(job.spec && job.spec.objective && job.spec.objective.kind === "pareto");
        const doneNow = list.trials.reduce((sum, trial) => sum + trial.generations_done, 0);
        const front = pareto && doneNow > 0 && paretoShown !== doneNow ? await EJ.api.get(`/jobs/${id}/pareto`) : null;
        if (!context.active) return;
        renderHeader(job);
        if (front) {
          paretoShown = doneNow;
          const href = (i) => `#/jobs/${id}/pareto/${i}`;
          EJ.replace(paretoSection,
            h("h2", {}, `Pareto front: fitness against ${front.objectives[1]}`),
            h("p", { class: "muted small" }, `${front.points.length} points of the merged front of every trial (a line: the best fitness for each ${front.objectives[1]}); colours are trials. `,
              `Hypervolume ${EJ.num(front.hypervolume, 3)} above the reference [${front.reference.join(", ")}]. Click a point for its jump.`),
            EJ.paretoScatter(front, href),
            h("details", {}, h("summary", {}, "Every point, with its battery (100 jumps at 150 Wh/kg)"), EJ.paretoTable(front, href)));
          if (!paretoSection.isConnected) main.insertBefore(paretoSection, chartsSection);
        }
        if (!charts) charts = makeCharts(gammaMin);
        else {
          charts.refreshShare();
          charts.all.forEach((chart) => chart.refresh());
        }
        renderBest(best, job);
        renderTrials(job);
        if (!ready) {
          ready = true;
          context.ready();
        }
        // The trials are read after the job: once the job is finished, they are final.
        if (!EJ.isFinished(job.status)) context.later(refresh, 2000, "poll");
      } catch (error) {
        if (!context.active) return;
        if (!ready) {
          EJ.replace(header, breadcrumb(["Jobs", "#/"], [`#${id}`, null]), EJ.errorBox(error));
          context.failed(error);
          context.ready();
          ready = true;
          if (error.status === 404) return;
        }
        context.later(refresh, 5000, "poll");
      }
    }
    refresh();
    return { destroy: () => views.forEach((view) => view.destroy()) };
  };

  // ---- the trial page and the best-jump page ---------------------------------------------

  /** Load and show the jump of a trajectory URL into `section`, replacing the previous one. */
  async function showJump(section, url, holder) {
    const result = await EJ.api.get(url);
    if (holder.view) holder.view.destroy();
    EJ.replace(section, h("h2", {}, "The jump"),
      h("p", { class: "muted small" }, "Stance phase as simulated (plots like the paper's Fig. 4), then the stick figure; the plots' cursors follow the animation."));
    holder.view = new EJ.JumpView(section, result);
    return result;
  }

  EJ.pages.trial = function trialPage(main, target, context) {
    const { id, trial } = target;
    const holder = { view: null };
    const views = [];
    const header = h("section", { class: "card" }, h("p", { class: "muted" }, "Loading trial…"));
    const chartsSection = h("section", { class: "card" }, h("h2", {}, "History"));
    const grid = h("div", { class: "chart-grid" });
    chartsSection.appendChild(grid);
    const genomeSection = h("section", { class: "card" }, h("h2", {}, "Best genome of this trial"));
    const jumpSection = h("section", { class: "card" }, h("h2", {}, "The jump"), h("p", { class: "muted" }, "No result yet."));
    main.append(header, chartsSection, genomeSection, jumpSection);
    const history = new TrialHistory(id, trial);
    let job = null;
    let fitnessChart = null, diversityChart = null;
    let shownFitness;
    let ready = false;

    function columns() {
      const xs = history.generations.map((g) => g.generation);
      return {
        xs,
        fitness: [xs, history.generations.map((g) => g.best_fitness), history.generations.map((g) => g.mean_fitness), history.generations.map((g) => g.worst_fitness)],
        diversity: [xs, history.generations.map((g) => g.diversity), xs.map(() => history.detail.gamma_min)],
        explore: history.generations.map((g) => (g.mode === "explore" ? 1 : 0)),
      };
    }

    async function refresh() {
      if (!context.active) return;
      try {
        if (!job || !EJ.isFinished(job.status)) job = await EJ.api.get(`/jobs/${id}`);
        const detail = await history.fetch();
        if (!context.active) return;
        const t = detail.trial;
        document.title = `evojump — ${job.name} — trial ${trial}`;
        const previous = trial > 0 ? h("a", { class: "button", href: `#/jobs/${id}/trials/${trial - 1}` }, "‹ trial " + (trial - 1)) : null;
        const next = trial + 1 < job.trials ? h("a", { class: "button", href: `#/jobs/${id}/trials/${trial + 1}` }, "trial " + (trial + 1) + " ›") : null;
        EJ.replace(header,
          breadcrumb(["Jobs", "#/"], [job.name, `#/jobs/${id}`], [`trial ${trial}`, null]),
          h("div", { class: "title-row" }, h("h1", {}, `Trial ${trial}`), EJ.badge(t.status), h("span", { class: "muted" }, `of job #${id} `, h("a", { href: `#/jobs/${id}` }, job.name)),
            h("span", { class: "spacer" }), previous, next, h("a", { class: "button", href: `#/jobs/${id}/best` }, "Job's best ▸")),
          EJ.isFinished(job.status) ? null : refreshNote(2),
          keyValues([
            ["best height", detail.best ? `${EJ.num(detail.best.height, 4)} m` : "—"],
            ["best fitness", EJ.num(t.best_fitness, 4)],
            ["generation found", t.best_generation === null ? "—" : String(t.best_generation)],
            ["generations", `${t.generations_done}/${job.generations}`],
            ["evaluations", EJ.int(t.evaluations)],
            ["attempts", t.failures ? `${t.attempts} (${t.failures} ended in an error)` : String(t.attempts)],
            ...(t.error ? [["error", t.error]] : []),
            ["started", EJ.time(t.started_at)],
            ["finished", EJ.time(t.finished_at)],
          ]));
        const c = columns();
        const share = () => EJ.exploreIntervals(c.xs, c.explore, c.xs.map(() => 1));
        if (!fitnessChart) {
          fitnessChart = new EJ.Chart(grid, {
            key: "trial-fitness", title: "Fitness per generation", xLabel: "generation k", xIntegers: true, yLabel: "fitness F",
            note: "Best, mean and worst of the population; the band spans worst to best.",
            series: [EJ.boldSeries("best", EJ.palette[0]), EJ.boldSeries("mean", EJ.palette[2], { width: 1.5 }), EJ.boldSeries("worst", "#999999", { width: 1 })],
            bands: [{ series: [1, 3], fill: EJ.alpha(EJ.palette[0], 0.08) }],
            data: c.fitness,
          });
          diversityChart = new EJ.Chart(grid, {
            key: "trial-diversity", title: "Diversity γ(k) and GA mode", xLabel: "generation k", xIntegers: true, yLabel: "γ(k)",
            note: `Shaded: exploration (p_c1, uniform mutation); white: exploitation; dashed: γ_min = ${EJ.num(detail.gamma_min, 4)}.`,
            series: [EJ.boldSeries("γ(k)", EJ.palette[4]), EJ.dashedSeries(`γ_min = ${EJ.num(detail.gamma_min, 4)}`, "#d62728")],
            data: c.diversity,
            hooks: { drawClear: [EJ.shadeHook(() => (diversityChart && diversityChart.shade ? diversityChart.shade() : []), "#ff7f0e")] },
          });
          views.push(fitnessChart, diversityChart);
        } else {
          fitnessChart.setData(c.fitness);
        }
        diversityChart.shade = share;
        diversityChart.setData(c.diversity);
        if (detail.best && shownFitness !== detail.best.fitness) {
          shownFitness = detail.best.fitness;
          EJ.replace(genomeSection, h("h2", {}, "Best genome of this trial"),
            h("p", {}, "Height ", h("strong", { class: "mono", "data-best-height": String(detail.best.height) }, `${EJ.num(detail.best.height, 4)} m`), `, fitness ${EJ.num(detail.best.fitness, 4)}, generation ${detail.best.generation}.`),
            EJ.genomeTable(detail.best.genome));
          await showJump(jumpSection, `/jobs/${id}/trials/${trial}/trajectory?stride=5`, holder);
        }
        if (!ready) {
          ready = true;
          context.ready();
        }
        if (!EJ.isFinished(job.status) && !["done", "cancelled", "failed"].includes(t.status)) context.later(refresh, 2000, "poll");
      } catch (error) {
        if (!context.active) return;
        if (!ready) {
          EJ.replace(header, breadcrumb(["Jobs", "#/"], [`#${id}`, `#/jobs/${id}`], [`trial ${trial}`, null]), EJ.errorBox(error));
          ready = true;
          context.failed(error);
          context.ready();
          if (error.status === 404) return;
        }
        context.later(refresh, 5000, "poll");
      }
    }
    refresh();
    return {
      destroy() {
        views.forEach((view) => view.destroy());
        if (holder.view) holder.view.destroy();
      },
    };
  };

  EJ.pages.best = function bestPage(main, target, context) {
    const { id } = target;
    const holder = { view: null };
    const header = h("section", { class: "card" }, h("p", { class: "muted" }, "Loading the best genome…"));
    const genomeSection = h("section", { class: "card" });
    const jumpSection = h("section", { class: "card" });
    main.append(header, genomeSection, jumpSection);
    let shownFitness;
    let ready = false;

    async function refresh() {
      if (!context.active) return;
      try {
        const job = await EJ.api.get(`/jobs/${id}`);
        const view = await EJ.api.get(`/jobs/${id}/best`);
        if (!context.active) return;
        document.title = `evojump — ${job.name} — best jump`;
        const b = view.best;
        EJ.replace(header,
          breadcrumb(["Jobs", "#/"], [job.name, `#/jobs/${id}`], ["best jump", null]),
          h("div", { class: "title-row" }, h("h1", {}, "Best jump of ", h("span", { class: "job-title" }, job.name)), EJ.badge(job.status), h("span", { class: "spacer" }),
            b ? h("a", { class: "button", href: `#/jobs/${id}/trials/${b.trial}` }, `Trial ${b.trial} ▸`) : null),
          b ? h("p", {}, "Height ", h("strong", { class: "mono", "data-best-height": String(b.height) }, `${EJ.num(b.height, 4)} m`),
            `, fitness ${EJ.num(b.fitness, 4)}, found by trial ${b.trial} in generation ${b.generation}.`)
            : h("p", { class: "muted" }, "No result yet: the first generation has not been written."));
        if (b && shownFitness !== b.fitness) {
          shownFitness = b.fitness;
          EJ.replace(genomeSection, h("h2", {}, "Best genome"), EJ.genomeTable(b.genome));
          await showJump(jumpSection, `/jobs/${id}/best/trajectory?stride=5`, holder);
        }
        if (!ready) {
          ready = true;
          context.ready();
        }
        if (!EJ.isFinished(job.status)) context.later(refresh, 3000, "poll");
      } catch (error) {
        if (!context.active) return;
        if (!ready) {
          EJ.replace(header, breadcrumb(["Jobs", "#/"], [`#${id}`, `#/jobs/${id}`], ["best jump", null]), EJ.errorBox(error));
          ready = true;
          context.failed(error);
          context.ready();
          if (error.status === 404) return;
        }
        context.later(refresh, 5000, "poll");
      }
    }
    refresh();
    return { destroy: () => holder.view && holder.view.destroy() };
  };

  // ---- the compare page --------------------------------------------------------------------

  EJ.pages.compare = function comparePage(main, target, context) {
    const wanted = (target.params.get("jobs") || "").split(",").map((part) => part.trim()).filter((part) => /^\d{1,15}$/.test(part)).map(Number);
    const ids = [...new Set(wanted)];
    const views = [];
    const picker = h("section", { class: "card" }, h("h1", {}, "Compare jobs"), h("p", { class: "muted" }, "Loading jobs…"));
    const results = h("section", { class: "card compare-results" });
    main.append(picker, results);
    let pending = 2;
    const done = () => {
      pending--;
      if (pending === 0) context.ready();
    };

    (async () => {
      try {
        const list = await EJ.api.get("/jobs?limit=100");
        if (!context.active) return;
        const chosen = new Set(ids);
        const button = h("button", { type: "button", class: "primary" }, "Compare");
        const update = () => {
          button.disabled = chosen.size < 2;
          button.textContent = chosen.size < 2 ? "Pick two or more jobs" : `Compare ${chosen.size} jobs`;
        };
        button.addEventListener("click", () => {
          window.location.hash = `#/compare?jobs=${[...chosen].sort((a, b) => a - b).join(",")}`;
        });
        const rows = list.jobs.map((job) => {
          const box = h("input", { type: "checkbox", checked: chosen.has(job.id), "aria-label": `compare job ${job.id}`, onchange: () => {
            if (box.checked) chosen.add(job.id);
            else chosen.delete(job.id);
            update();
          } });
          return h("tr", { "data-job": String(job.id) }, h("td", {}, box), h("td", { class: "num" }, `#${job.id}`),
            h("td", {}, h("a", { href: `#/jobs/${job.id}` }, job.name)),
            h("td", {}, job.preset || "custom"), h("td", {}, EJ.badge(job.status)),
            h("td", { class: "num mono" }, EJ.num(job.best_fitness, 4)), h("td", { class: "muted small" }, EJ.summaryAfterPreset(job)));
        });
        EJ.replace(picker, h("div", { class: "toolbar" }, h("h1", {}, "Compare jobs"), h("span", { class: "spacer" }), button),
          h("details", { open: ids.length < 2 }, h("summary", {}, "Pick jobs"),
            h("div", { class: "table-wrap" }, h("table", { class: "data", "data-table": "picker" },
              h("thead", {}, h("tr", {}, ["", "id", "name", "preset", "status", "best fitness", "problem"].map((label) => h("th", { scope: "col" }, label)))),
              h("tbody", {}, rows)))));
        update();
      } catch (error) {
        EJ.replace(picker, h("h1", {}, "Compare jobs"), EJ.errorBox(error));
        context.failed(error);
      }
      done();
    })();

    (async () => {
      if (ids.length === 0) {
        EJ.replace(results, h("p", { class: "muted" }, "Pick two or more jobs above, then Compare."));
        done();
        return;
      }
      try {
        const view = await EJ.api.get(`/compare?jobs=${ids.join(",")}`);
        if (!context.active) return;
        renderComparison(results, view, views);
      } catch (error) {
        EJ.replace(results, EJ.errorBox(error));
        context.failed(error);
      }
      done();
    })();
    return { destroy: () => views.forEach((view) => view.destroy()) };
  };

  function renderComparison(section, view, views) {
    const jobs = view.jobs;
    const names = new Map(jobs.map((job) => [job.id, job.name]));
    const colorOf = (index) => EJ.palette[index % EJ.palette.length];
    EJ.replace(section, h("h2", {}, "Median convergence"));
    // One x axis over every job's generations.
    let maxGeneration = -1;
    for (const job of jobs) for (const point of job.convergence) maxGeneration = Math.max(maxGeneration, point.generation);
    const xs = [];
    for (let k = 0; k <= maxGeneration; k++) xs.push(k);
    const series = [], data = [xs], bands = [];
    jobs.forEach((job, j) => {
      const color = colorOf(j);
      const at = new Map(job.convergence.map((point) => [point.generation, point]));
      const column = (field) => xs.map((k) => (at.has(k) ? at.get(k)[field] : null));
      const base = series.length + 1;
      series.push(EJ.edgeSeries(`#${job.id} q3`, color), EJ.edgeSeries(`#${job.id} q1`, color), EJ.boldSeries(`#${job.id} ${job.name}`, color));
      data.push(column("q3"), column("q1"), column("median"));
      bands.push({ series: [base, base + 1], fill: EJ.alpha(color, 0.16) });
    });
    if (xs.length) {
      views.push(new EJ.Chart(section, {
        key: "compare-convergence", title: "Best fitness so far per generation: median over trials with IQR bands",
        note: "One colour per job; the band spans the first to the third quartile of the trials' best fitness so far at each generation.",
        xLabel: "generation k", xIntegers: true, yLabel: "best fitness F", series, data, bands, height: 320,
      }));
      views.push(evaluationsChart(section, jobs, colorOf));
    } else {
      section.appendChild(h("p", { class: "muted" }, "No generation has been written yet."));
    }

    section.appendChild(h("h2", {}, "Trial bests"));
    section.appendChild(h("div", { class: "table-wrap" }, h("table", { class: "data", "data-table": "compare" },
      h("thead", {}, h("tr", {}, ["", "job", "optimiser", "status", "trials", "best", "median", "IQR (q1–q3)", "mean ± sd", reachLabel(view)].map((label) => h("th", { scope: "col" }, label)))),
      h("tbody", {}, jobs.map((job, j) => {
        const s = job.stats;
        const swatch = h("span", { class: "swatch" });
        swatch.style.background = colorOf(j);
        return h("tr", { "data-job": String(job.id) },
          h("td", {}, swatch),
          h("td", {}, h("a", { href: `#/jobs/${job.id}` }, `#${job.id} `, job.name), h("div", { class: "muted small" }, EJ.summaryAfterName(job))),
          h("td", { "data-optimiser": job.optimiser }, OPTIMISER_NAMES[job.optimiser] || job.optimiser),
          h("td", {}, EJ.badge(job.status)),
          h("td", { class: "num mono" }, s ? String(s.count) : "0"),
          h("td", { class: "num mono" }, EJ.num(job.best, 4)),
          h("td", { class: "num mono" }, s ? EJ.num(s.median, 4) : "—"),
          h("td", { class: "num mono" }, s ? `${EJ.num(s.iqr, 4)} (${EJ.num(s.q1, 4)}–${EJ.num(s.q3, 4)})` : "—"),
          h("td", { class: "num mono" }, s ? `${EJ.num(s.mean, 4)} ± ${EJ.num(s.sd, 4)}` : "—"),
          h("td", { class: "num mono", "data-reached": String(job.reach.trials_reached) }, reachText(job.reach)));
      })))));
    section.appendChild(stripChart(jobs, colorOf));

    section.appendChild(h("h2", {}, "Mann–Whitney U test"));
    if (!view.pairs.length) {
      section.appendChild(h("p", { class: "muted" }, "Pick a second job to test."));
      return;
    }
    section.appendChild(h("p", { class: "muted small" }, "Two-sided, on the trials' best fitness (normal approximation with tie and continuity correction). U counts the pairs where the first job's trial is better."));
    section.appendChild(h("div", { class: "table-wrap" }, h("table", { class: "data", "data-table": "mann-whitney" },
      h("thead", {}, h("tr", {}, ["first", "second", "U", "z", "p", "at the 5 % level"].map((label) => h("th", { scope: "col" }, label)))),
      h("tbody", {}, view.pairs.map((pair) => {
        const test = pair.mann_whitney;
        return h("tr", { "data-pair": `${pair.a}-${pair.b}` },
          h("td", {}, `#${pair.a} `, names.get(pair.a)), h("td", {}, `#${pair.b} `, names.get(pair.b)),
          h("td", { class: "num mono" }, test ? EJ.num(test.u, 1) : "—"),
          h("td", { class: "num mono" }, test ? EJ.num(test.z, 3) : "—"),
          h("td", { class: "num mono", "data-p-value": test ? String(test.p_value) : "" }, test ? EJ.pValue(test.p_value) : "—"),
          h("td", {}, test ? (test.p_value < 0.05 ? "the distributions differ" : "no evidence of a difference") : "a job has no trial results"));
      })))));
  }

  const OPTIMISER_NAMES = { ga: "GA", de: "DE", cmaes: "CMA-ES", mapelites: "MAP-Elites" };

  function reachLabel(view) {
    const percent = `${EJ.num(view.fraction * 100, 1)} %`;
    return view.target === null ? `evaluations to ${percent} of the best` : `evaluations to ${percent} of the best (${EJ.num(view.target, 4)}): trials, median [q1–q3]`;
  }

  function reachText(reach) {
    const e = reach.evaluations;
    const counts = `${reach.trials_reached}/${reach.trials}`;
    return e ? `${counts}, ${EJ.num(e.median, 0)} [${EJ.num(e.q1, 0)}–${EJ.num(e.q3, 0)}]` : `${counts}, not reached`;
  }

  /**
   * The same medians and IQR bands against evaluations (the median evaluations of the trials
   * at each generation): the fair axis between optimisers of different population sizes.
   */
  function evaluationsChart(section, jobs, colorOf) {
    const xs = [...new Set(jobs.flatMap((job) => job.convergence.map((point) => point.evaluations)))].sort((a, b) => a - b);
    const series = [], data = [xs], bands = [];
    const gaps = { spanGaps: true };
    jobs.forEach((job, j) => {
      const color = colorOf(j);
      const at = new Map(job.convergence.map((point) => [point.evaluations, point]));
      const column = (field) => xs.map((x) => (at.has(x) ? at.get(x)[field] : null));
      const base = series.length + 1;
      series.push(Object.assign(EJ.edgeSeries(`#${job.id} q3`, color), gaps), Object.assign(EJ.edgeSeries(`#${job.id} q1`, color), gaps),
        EJ.boldSeries(`#${job.id} ${job.name}`, color, gaps));
      data.push(column("q3"), column("q1"), column("median"));
      bands.push({ series: [base, base + 1], fill: EJ.alpha(color, 0.16) });
    });
    return new EJ.Chart(section, {
      key: "compare-evaluations", title: "Best fitness so far against evaluations: median over trials with IQR bands",
      note: "The same curves on the number of simulations run (median over the trials at each generation), so that optimisers and population sizes compare on equal cost.",
      xLabel: "evaluations", xIntegers: true, yLabel: "best fitness F", series, data, bands, height: 320,
    });
  }

  /** Every trial's best fitness as a dot, one row per job (SVG). */
  function stripChart(jobs, colorOf) {
    const values = jobs.flatMap((job) => job.trial_bests);
    const figure = h("figure", { class: "strip", "data-chart": "trial-bests" }, h("figcaption", {}, h("h3", {}, "Each trial's best fitness")));
    if (!values.length) return figure;
    let low = Math.min(...values), high = Math.max(...values);
    if (high - low < 1e-9) { low -= 0.05; high += 0.05; }
    const pad = (high - low) * 0.05;
    low -= pad; high += pad;
    const width = 900, rowHeight = 34, left = 250, right = 20, top = 10;
    const height = top + rowHeight * jobs.length + 30;
    const x = (v) => left + ((v - low) / (high - low)) * (width - left - right);
    const svg = EJ.s("svg", { viewBox: `0 0 ${width} ${height}`, class: "strip-svg", role: "img", "aria-label": "trial bests per job" });
    // Round ticks: a step of 1, 2 or 5 × 10^n giving about five of them.
    const raw = (high - low) / 5;
    const power = Math.pow(10, Math.floor(Math.log10(raw)));
    const step = [1, 2, 5, 10].map((m) => m * power).find((candidate) => candidate >= raw);
    const decimals = Math.max(0, -Math.floor(Math.log10(step)));
    for (let v = Math.ceil(low / step) * step; v <= high; v += step) {
      svg.appendChild(EJ.s("line", { class: "tick", x1: x(v), x2: x(v), y1: top, y2: height - 24 }));
      svg.appendChild(EJ.s("text", { class: "tick-label", x: x(v), y: height - 8, "text-anchor": "middle" }, v.toFixed(decimals)));
    }
    jobs.forEach((job, j) => {
      const y = top + rowHeight * j + rowHeight / 2;
      svg.appendChild(EJ.s("text", { class: "row-label", x: left - 10, y: y + 4, "text-anchor": "end" }, `#${job.id} ${job.name.length > 30 ? `${job.name.slice(0, 29)}…` : job.name}`));
      job.trial_bests.forEach((v, i) => {
        const jitter = ((i * 7919) % 11) / 11 - 0.5;
        svg.appendChild(EJ.s("circle", { class: "dot", cx: x(v), cy: y + jitter * 14, r: 5, fill: EJ.alpha(colorOf(j), 0.7) }));
      });
      if (job.stats) {
        svg.appendChild(EJ.s("line", { class: "median", x1: x(job.stats.median), x2: x(job.stats.median), y1: y - 12, y2: y + 12, stroke: colorOf(j) }));
      }
    });
    figure.appendChild(svg);
    figure.dataset.rendered = "1";
    return figure;
  }
})();
