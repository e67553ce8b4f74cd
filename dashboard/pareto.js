// evojump dashboard — a Pareto job's front (height against energy or power, coloured by
// trial, the merged front as a line; a point opens its jump view) and the jump view of one
// front point.
(function () {
  "use strict";
  const { h, s } = EJ;

  /** Nice tick values covering [lo, hi]. */
  function ticks(lo, hi, count) {
    const span = hi - lo || 1;
    const step0 = span / count;
    const magnitude = Math.pow(10, Math.floor(Math.log10(step0)));
    const step = [1, 2, 5, 10].map((m) => m * magnitude).find((m) => m >= step0) || step0;
    const out = [];
    for (let v = Math.ceil(lo / step) * step; v <= hi + 1e-12; v += step) out.push(Number(v.toPrecision(12)));
    return out;
  }

  /**
   * The scatter of a `ParetoView`: x = the cost, y = the fitness; every point a circle in its
   * trial's colour, the merged front a line. `href(i)` is the link of point i.
   */
  EJ.paretoScatter = function paretoScatter(view, href) {
    const W = 760, H = 420, L = 64, R = 16, T = 16, B = 48;
    const points = view.points;
    const xs = points.map((p) => p.cost), ys = points.map((p) => p.fitness);
    const x0 = Math.min(0, ...xs), x1 = Math.max(1e-9, ...xs) * 1.04;
    const y0 = Math.min(0, ...ys), y1 = Math.max(1e-9, ...ys) * 1.04;
    const X = (v) => L + ((v - x0) / (x1 - x0)) * (W - L - R);
    const Y = (v) => H - B - ((v - y0) / (y1 - y0)) * (H - T - B);
    const svg = s("svg", { class: "pareto", viewBox: `0 0 ${W} ${H}`, width: W, height: H, role: "img",
      "aria-label": `Pareto front: fitness against ${view.objectives[1]}`, "data-points": String(points.length) });
    for (const v of ticks(x0, x1, 8)) {
      svg.appendChild(s("line", { class: "grid", x1: X(v), y1: T, x2: X(v), y2: H - B }));
      svg.appendChild(s("text", { class: "tick", x: X(v), y: H - B + 16, "text-anchor": "middle" }, String(v)));
    }
    for (const v of ticks(y0, y1, 6)) {
      svg.appendChild(s("line", { class: "grid", x1: L, y1: Y(v), x2: W - R, y2: Y(v) }));
      svg.appendChild(s("text", { class: "tick", x: L - 6, y: Y(v) + 4, "text-anchor": "end" }, String(v)));
    }
    svg.appendChild(s("line", { class: "axis", x1: L, y1: H - B, x2: W - R, y2: H - B }));
    svg.appendChild(s("line", { class: "axis", x1: L, y1: T, x2: L, y2: H - B }));
    svg.appendChild(s("text", { class: "label", x: (L + W - R) / 2, y: H - 8, "text-anchor": "middle" }, `${view.objectives[1]} (${view.cost_unit})`));
    svg.appendChild(s("text", { class: "label", x: 14, y: (T + H - B) / 2, "text-anchor": "middle", transform: `rotate(-90 14 ${(T + H - B) / 2})` }, "fitness F (m)"));
    // The merged front as a staircase: the best fitness reachable at each cost.
    let d = "";
    points.forEach((p, i) => {
      d += i === 0 ? `M ${X(p.cost)} ${Y(p.fitness)}` : ` H ${X(p.cost)} V ${Y(p.fitness)}`;
    });
    if (points.length) svg.appendChild(s("path", { class: "front-line", d }));
    points.forEach((p, i) => {
      const color = EJ.palette[p.trial % EJ.palette.length];
      const link = s("a", { href: href(i), "data-pareto-point": String(i) },
        s("circle", { cx: X(p.cost), cy: Y(p.fitness), r: 4.5, fill: color, stroke: "#fff", "stroke-width": 1 },
          s("title", {}, `trial ${p.trial}, generation ${p.generation}: fitness ${EJ.num(p.fitness, 4)}, ${view.objectives[1]} ${EJ.num(p.cost, 2)} ${view.cost_unit}`)));
      svg.appendChild(link);
    });
    const trials = [...new Set(points.map((p) => p.trial))].sort((a, b) => a - b);
    const legend = h("div", { class: "legend" }, trials.slice(0, 30).map((t) => {
      const swatch = h("span", { class: "swatch" });
      swatch.style.background = EJ.palette[t % EJ.palette.length];
      return h("span", { class: "legend-item" }, swatch, `trial ${t}`);
    }));
    return h("div", { class: "pareto-chart" }, svg, legend);
  };

  /** The table of the front's points, cost ascending. */
  EJ.paretoTable = function paretoTable(view, href) {
    const rows = view.points.map((p, i) => h("tr", {},
      h("td", { class: "mono" }, h("a", { href: href(i) }, String(i))),
      h("td", { class: "mono" }, EJ.num(p.fitness, 4)),
      h("td", { class: "mono" }, EJ.num(p.height, 4)),
      h("td", { class: "mono" }, EJ.num(p.evaluation.energy_elec, 2)),
      h("td", { class: "mono" }, EJ.num(p.evaluation.power_peak, 1)),
      h("td", { class: "mono" }, EJ.num(1000 * p.battery.mass_kg, 1)),
      h("td", {}, `trial ${p.trial}, gen ${p.generation}`)));
    return h("div", { class: "table-wrap" }, h("table", { class: "data", "data-table": "pareto" },
      h("thead", {}, h("tr", {}, ["#", "fitness", "height (m)", "E_elec (J)", "P_peak (W)", "battery (g)", "found in"].map((c) => h("th", {}, c)))),
      h("tbody", {}, rows)));
  };

  /** The jump view of point `index` of a Pareto job's merged front. */
  EJ.pages.paretoPoint = function paretoPointPage(main, target, context) {
    const { id, index } = target;
    const holder = { view: null };
    const header = h("section", { class: "card" }, h("p", { class: "muted" }, "Loading the front…"));
    const jumpSection = h("section", { class: "card" });
    main.append(header, jumpSection);
    (async () => {
      try {
        const job = await EJ.api.get(`/jobs/${id}`);
        const view = await EJ.api.get(`/jobs/${id}/pareto`);
        const point = view.points[index];
        if (!point) throw Object.assign(new Error(`the front has no point ${index} (it has ${view.points.length})`), { status: 404 });
        document.title = `evojump — ${job.name} — front point ${index}`;
        EJ.replace(header,
          h("nav", { class: "crumbs" }, h("a", { href: "#/" }, "Jobs"), " / ", h("a", { href: `#/jobs/${id}` }, job.name), " / ", `front point ${index}`),
          h("h1", {}, `Front point ${index} of `, h("span", { class: "job-title" }, job.name)),
          h("p", {}, "Height ", h("strong", { class: "mono" }, `${EJ.num(point.height, 4)} m`), ` for ${EJ.num(point.cost, 2)} ${view.cost_unit} of ${view.objectives[1]}; `,
            `found by trial ${point.trial} in generation ${point.generation}.`),
          EJ.genomeTable(point.genome));
        const result = await EJ.api.get(`/jobs/${id}/pareto/${index}/trajectory?stride=5`);
        EJ.replace(jumpSection, h("h2", {}, "The jump"),
          h("p", { class: "muted small" }, "Stance phase as simulated (plots like the paper's Fig. 4), then the stick figure."));
        holder.view = new EJ.JumpView(jumpSection, result);
      } catch (error) {
        EJ.replace(header, EJ.errorBox(error));
        context.failed(error);
      }
      context.ready();
    })();
    return { destroy: () => holder.view && holder.view.destroy() };
  };
})();
