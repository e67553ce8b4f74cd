// evojump dashboard — the jump view: plots like the paper's Fig. 4 and an animated stick
// figure of the leg, both from one trajectory (`GET …/trajectory`).
//
// Geometry (docs/model.md §3): the hip (body) is at (0, y) on a vertical rail, the foot at
// (x_f0, 0); angles are from the vertical; the thigh runs from the knee up to the hip at
// angle θ_t, the shank from the foot up to the knee at θ_s:
//   knee = hip − l·(sin θ_t, cos θ_t),   foot = knee − l·(sin θ_s, cos θ_s).
// The stance is simulated; the flight after liftoff is ballistic (not simulated) and is drawn
// with the last stance posture, up to the top of flight.
"use strict";

(function () {
  const EJ = window.EJ;
  const { h, s } = EJ;

  const G = 9.81; // m/s², docs/model.md §1
  const PSI_MIN = (50.5 * Math.PI) / 180; // knee hard stop (interior knee angle), docs/model.md §1

  /** Hip height at the knee hard stop for a foot at x_f (the lowest allowed body height). */
  /** Hip height of the knee hard stop (law of cosines at the interior angle Ψ_min). */
  function kneeStopHeight(links, xf) {
    const { lt, ls, psiMin } = links;
    const d = Math.sqrt(lt * lt + ls * ls - 2 * lt * ls * Math.cos(psiMin));
    return d > Math.abs(xf) ? Math.sqrt(d * d - xf * xf) : null;
  }

  /** The robot's links from a trajectory (older answers: one segment length). */
  function linksOf(trajectory) {
    const l = trajectory.segment_length;
    return {
      lt: trajectory.l_t ?? l,
      ls: trajectory.l_s ?? l,
      psiMin: trajectory.psi_min ?? PSI_MIN,
    };
  }

  /** The columns of a trajectory by name. */
  function columnsOf(trajectory) {
    const out = {};
    trajectory.columns.forEach((name, i) => (out[name] = trajectory.data[i]));
    return out;
  }

  /** Stance samples plus ballistic flight frames up to the top of flight. */
  function framesOf(trajectory, evaluation) {
    const c = columnsOf(trajectory);
    const frames = [];
    for (let i = 0; i < c.t.length; i++) {
      frames.push({
        t: c.t[i], y: c.y[i], thetaT: c.theta_t[i], thetaS: c.theta_s[i],
        fx: c.f_x[i], fy: c.f_y[i], phase: "stance", index: i,
      });
    }
    const last = frames[frames.length - 1];
    const v = evaluation.liftoff_velocity;
    if (last && evaluation.end_reason === "liftoff" && v !== null && v > 0) {
      const t0 = evaluation.liftoff_time !== null ? evaluation.liftoff_time : last.t;
      const y0 = evaluation.liftoff_height !== null ? evaluation.liftoff_height : last.y;
      const tTop = v / G;
      const dt = c.t.length > 1 ? c.t[1] - c.t[0] : 0.001;
      for (let tau = dt; tau < tTop + dt / 2; tau += dt) {
        const time = Math.min(tau, tTop);
        frames.push({
          t: t0 + time, y: y0 + v * time - (G * time * time) / 2, thetaT: last.thetaT,
          thetaS: last.thetaS, fx: 0, fy: 0, phase: "flight", index: null,
        });
      }
    }
    return frames;
  }

  /** Joint positions of one frame. */
  function pose(frame, links) {
    const hip = [0, frame.y];
    const knee = [hip[0] - links.lt * Math.sin(frame.thetaT), hip[1] - links.lt * Math.cos(frame.thetaT)];
    const foot = [knee[0] - links.ls * Math.sin(frame.thetaS), knee[1] - links.ls * Math.cos(frame.thetaS)];
    return { hip, knee, foot };
  }

  /** The stick figure of the leg: an SVG scene with a player. */
  class LegAnimation {
    constructor(parent, trajectory, evaluation, onFrame) {
      this.l = linksOf(trajectory);
      this.mu = trajectory.mu;
      this.frames = framesOf(trajectory, evaluation);
      this.height = evaluation.height;
      this.onFrame = onFrame;
      this.playing = false;
      this.speed = 0.1;
      this.frameIndex = 0;
      this.raf = null;

      const poses = this.frames.map((f) => pose(f, this.l));
      let xMin = -0.05, xMax = 0.05, yMax = Math.max(this.height || 0, 0.3);
      for (const p of poses) {
        for (const point of [p.hip, p.knee, p.foot]) {
          xMin = Math.min(xMin, point[0]);
          xMax = Math.max(xMax, point[0]);
          yMax = Math.max(yMax, point[1]);
        }
      }
      const yMin = -0.04;
      yMax += 0.07;
      const half = Math.max(xMax - 0, 0 - xMin, 0.22) + 0.07;
      this.view = { xMin: -half, xMax: half, yMin, yMax };
      const pixelHeight = 440;
      this.scale = pixelHeight / (yMax - yMin);
      const pixelWidth = Math.round((2 * half) * this.scale);
      this.maxForce = Math.max(1, ...this.frames.map((f) => Math.hypot(f.fx, f.fy)));

      const P = (point) => [(point[0] - this.view.xMin) * this.scale, (this.view.yMax - point[1]) * this.scale];
      this.P = P;
      const [gx0, gy] = P([this.view.xMin, 0]);
      const [gx1] = P([this.view.xMax, 0]);
      const [railX, railTop] = P([0, yMax - 0.02]);

      const svg = s("svg", {
        class: "leg", viewBox: `0 0 ${pixelWidth} ${pixelHeight}`, width: pixelWidth, height: pixelHeight,
        role: "img", "aria-label": "stick figure of the leg", "data-frames": String(this.frames.length),
      });
      const defs = s("defs", {},
        s("marker", { id: "arrow-ok", viewBox: "0 0 10 10", refX: "8", refY: "5", markerWidth: "6", markerHeight: "6", orient: "auto-start-reverse" },
          s("path", { d: "M 0 0 L 10 5 L 0 10 z", fill: "#2ca02c" })),
        s("marker", { id: "arrow-slip", viewBox: "0 0 10 10", refX: "8", refY: "5", markerWidth: "6", markerHeight: "6", orient: "auto-start-reverse" },
          s("path", { d: "M 0 0 L 10 5 L 0 10 z", fill: "#d62728" })));
      svg.appendChild(defs);
      // Ground with hatching.
      const hatch = [];
      for (let x = gx0; x < gx1; x += 12) hatch.push(`M ${x} ${gy + 12} L ${x + 12} ${gy}`);
      svg.appendChild(s("path", { class: "ground-hatch", d: hatch.join(" ") }));
      svg.appendChild(s("line", { class: "ground", x1: gx0, y1: gy, x2: gx1, y2: gy }));
      // The rail the body slides on.
      svg.appendChild(s("line", { class: "rail", x1: railX, y1: railTop, x2: railX, y2: gy }));
      // Top of flight.
      if (this.height) {
        const [, hy] = P([0, this.height]);
        svg.appendChild(s("line", { class: "apex", x1: gx0 + 8, y1: hy, x2: gx1 - 8, y2: hy }));
        // Right of the rail: the knee bends to the left, so that side stays clear.
        svg.appendChild(s("text", { class: "apex-label", x: gx1 - 10, y: hy - 6, "text-anchor": "end" }, "top of flight"));
        svg.appendChild(s("text", { class: "apex-label", x: gx1 - 10, y: hy + 15, "text-anchor": "end" }, `h = ${EJ.num(this.height, 4)} m`));
      }
      const stop = kneeStopHeight(this.l, trajectory.x_f0);
      if (stop !== null) {
        const [, sy] = P([0, stop]);
        svg.appendChild(s("line", { class: "stop", x1: gx0 + 8, y1: sy, x2: railX - 8, y2: sy }));
        svg.appendChild(s("text", { class: "stop-label", x: gx0 + 10, y: sy + 13 }, "knee hard stop"));
      }
      // Ghost poses: a chronophotograph of the stance (and the top of flight).
      const ghosts = s("g", { class: "ghosts" });
      const stance = this.frames.filter((f) => f.phase === "stance");
      const ghostCount = 6;
      for (let g = 0; g < ghostCount && stance.length > 1; g++) {
        const frame = stance[Math.round((g * (stance.length - 1)) / (ghostCount - 1))];
        ghosts.appendChild(this.ghost(pose(frame, this.l)));
      }
      if (this.frames.length > stance.length) ghosts.appendChild(this.ghost(poses[poses.length - 1]));
      svg.appendChild(ghosts);
      // Friction cone and foot force.
      this.coneLeft = s("line", { class: "cone" });
      this.coneRight = s("line", { class: "cone" });
      this.force = s("line", { class: "force" });
      // The leg itself.
      this.shank = s("line", { class: "shank" });
      this.thigh = s("line", { class: "thigh" });
      this.knee = s("circle", { class: "knee", r: "6" });
      this.foot = s("circle", { class: "foot", r: "4.5" });
      this.body = s("rect", { class: "body", width: String(0.1 * this.scale), height: String(0.05 * this.scale), rx: "3" });
      this.hip = s("circle", { class: "hip", r: "4" });
      for (const element of [this.coneLeft, this.coneRight, this.force, this.shank, this.thigh, this.body, this.knee, this.foot, this.hip]) {
        svg.appendChild(element);
      }
      this.svg = svg;

      this.readout = h("div", { class: "readout mono" });
      this.playButton = h("button", { type: "button", class: "play", onclick: () => this.toggle() }, "▶ Play");
      this.slider = h("input", {
        type: "range", class: "time-slider", min: "0", max: String(this.frames.length - 1), step: "1", value: "0",
        "aria-label": "time",
        oninput: () => {
          this.pause();
          this.show(Number(this.slider.value));
        },
      });
      this.speedSelect = h("select", { "aria-label": "speed", onchange: () => (this.speed = Number(this.speedSelect.value)) },
        [0.02, 0.05, 0.1, 0.25, 1].map((v) => h("option", { value: String(v), selected: v === this.speed }, `${v}×`)));
      this.figure = h("figure", { class: "leg-figure", "data-chart": "leg", "data-rendered": "0" },
        h("figcaption", {}, h("h3", {}, "The leg (stick figure)"),
          h("p", { class: "note" }, "Body on its rail, thigh, knee and shank from the trajectory; arrow: foot force (red outside the friction cone). Faint: poses through the stance. Flight after liftoff is ballistic, not simulated.")),
        h("div", { class: "leg-stage" }, svg),
        h("div", { class: "player" }, this.playButton, this.slider, h("label", {}, "speed ", this.speedSelect)),
        this.readout);
      parent.appendChild(this.figure);
      this.show(0);
      this.figure.dataset.rendered = "1";
    }

    ghost(p) {
      const [hx, hy] = this.P(p.hip), [kx, ky] = this.P(p.knee), [fx, fy] = this.P(p.foot);
      return s("polyline", { class: "ghost", points: `${hx},${hy} ${kx},${ky} ${fx},${fy}` });
    }

    show(index) {
      this.frameIndex = Math.max(0, Math.min(this.frames.length - 1, index));
      const frame = this.frames[this.frameIndex];
      const p = pose(frame, this.l);
      const [hx, hy] = this.P(p.hip), [kx, ky] = this.P(p.knee), [fx, fy] = this.P(p.foot);
      const set = (element, attrs) => { for (const [k, v] of Object.entries(attrs)) element.setAttribute(k, String(v)); };
      set(this.thigh, { x1: hx, y1: hy, x2: kx, y2: ky });
      set(this.shank, { x1: kx, y1: ky, x2: fx, y2: fy });
      set(this.knee, { cx: kx, cy: ky });
      set(this.foot, { cx: fx, cy: fy });
      set(this.hip, { cx: hx, cy: hy });
      const bw = Number(this.body.getAttribute("width")), bh = Number(this.body.getAttribute("height"));
      set(this.body, { x: hx - bw / 2, y: hy - bh / 2 });
      const slipping = frame.phase === "stance" && Math.abs(frame.fx) > this.mu * frame.fy;
      if (frame.phase === "stance") {
        const length = (0.16 * this.scale) / this.maxForce;
        set(this.force, { x1: fx, y1: fy, x2: fx + frame.fx * length, y2: fy - frame.fy * length, visibility: "visible" });
        this.force.setAttribute("marker-end", slipping ? "url(#arrow-slip)" : "url(#arrow-ok)");
        this.force.setAttribute("class", slipping ? "force slip" : "force");
        const cone = 0.1 * this.scale, angle = Math.atan(this.mu);
        set(this.coneLeft, { x1: fx, y1: fy, x2: fx - cone * Math.sin(angle), y2: fy - cone * Math.cos(angle), visibility: "visible" });
        set(this.coneRight, { x1: fx, y1: fy, x2: fx + cone * Math.sin(angle), y2: fy - cone * Math.cos(angle), visibility: "visible" });
      } else {
        for (const element of [this.force, this.coneLeft, this.coneRight]) element.setAttribute("visibility", "hidden");
      }
      this.svg.dataset.frame = String(this.frameIndex);
      this.slider.value = String(this.frameIndex);
      const force = frame.phase === "stance"
        ? ` · f = (${EJ.num(frame.fx, 1)}, ${EJ.num(frame.fy, 1)}) N${slipping ? " · slipping" : ""}`
        : " · ballistic flight";
      this.readout.textContent = `t = ${EJ.num(frame.t, 4)} s · ${frame.phase} · y_b = ${EJ.num(frame.y, 4)} m${force}`;
      if (this.onFrame) this.onFrame(frame);
    }

    toggle() {
      if (this.playing) this.pause();
      else this.play();
    }

    play() {
      if (this.frameIndex >= this.frames.length - 1) this.show(0);
      this.playing = true;
      this.playButton.textContent = "❚❚ Pause";
      let last = performance.now();
      let simTime = this.frames[this.frameIndex].t;
      const step = (now) => {
        if (!this.playing) return;
        simTime += ((now - last) / 1000) * this.speed;
        last = now;
        let index = this.frameIndex;
        while (index + 1 < this.frames.length && this.frames[index + 1].t <= simTime) index++;
        this.show(index);
        if (index >= this.frames.length - 1) {
          this.pause();
          return;
        }
        this.raf = requestAnimationFrame(step);
      };
      this.raf = requestAnimationFrame(step);
    }

    pause() {
      this.playing = false;
      if (this.raf !== null) cancelAnimationFrame(this.raf);
      this.raf = null;
      this.playButton.textContent = "▶ Play";
    }

    destroy() {
      this.pause();
    }
  }

  /**
   * The jump view of one genome: `result` is a `BestTrajectory` (`best` + `trajectory`).
   * Four plots like Fig. 4 and the stick figure, with the plots' cursors following the
   * animation's time.
   */
  EJ.JumpView = class JumpView {
    constructor(parent, result) {
      this.charts = [];
      const trajectory = result.trajectory;
      const evaluation = result.best.evaluation;
      const c = columnsOf(trajectory);
      const tLiftoff = evaluation.liftoff_time;
      const stop = kneeStopHeight(linksOf(trajectory), trajectory.x_f0);
      const mu = trajectory.mu;
      this.current = null;

      const root = h("section", { class: "jump" });
      parent.appendChild(root);
      const layout = h("div", { class: "jump-layout" });
      const plots = h("div", { class: "jump-plots" });
      const side = h("div", { class: "jump-side" });
      layout.append(plots, side);
      root.appendChild(layout);

      const liftoffHook = EJ.vlineHook(() => tLiftoff, "#555", "liftoff");
      const t = c.t;
      this.height = new EJ.Chart(plots, {
        key: "jump-height", title: "(a) Body height y_b vs t",
        xLabel: "t (s)", yLabel: "y_b (m)",
        series: [
          EJ.boldSeries("y_b (m)", EJ.palette[0]),
          EJ.dashedSeries("knee hard stop (m)", "#888", { show: stop !== null }),
        ],
        data: [t, c.y, t.map(() => stop)],
        hooks: { draw: [liftoffHook] }, height: 220,
      });
      const springSeries = { label: "τ_s", stroke: EJ.palette[1], width: 2.5, points: { show: false }, facets: [{ scale: "x", auto: true }, { scale: "y", auto: true }], paths: uPlot.paths.linear() };
      this.spring = new EJ.Chart(plots, {
        key: "jump-spring", title: "(b) Knee spring torque τ_s vs body height y_b",
        note: "The loop shows how the spring is loaded and released as the body moves.",
        xLabel: "y_b (m)", yLabel: "τ_s (N·m)", mode: 2, legend: false,
        series: [springSeries],
        data: [null, [c.y, c.tau_s]],
        hooks: { draw: [EJ.dotHook(() => (this.current && this.current.index !== null ? [c.y[this.current.index], c.tau_s[this.current.index]] : null), EJ.palette[3])] },
        height: 220,
      });
      const stepped = uPlot.paths.stepped({ align: 1 });
      this.currents = new EJ.Chart(plots, {
        key: "jump-currents", title: "(c) Commanded vs realised motor currents",
        note: "Dashed: commanded by the profile; solid: realised after the voltage limit.",
        xLabel: "t (s)", yLabel: "current (A)",
        series: [
          EJ.dashedSeries("hip commanded", EJ.palette[0], { paths: stepped }),
          EJ.boldSeries("hip realised", EJ.palette[0], { width: 2 }),
          EJ.dashedSeries("knee commanded", EJ.palette[3], { paths: stepped }),
          EJ.boldSeries("knee realised", EJ.palette[3], { width: 2 }),
        ],
        data: [t, c.i_h_cmd, c.i_h, c.i_k_cmd, c.i_k],
        hooks: { draw: [liftoffHook] }, height: 220,
      });
      const slipIntervals = [];
      for (let i = 0; i + 1 < t.length; i++) {
        if (Math.abs(c.f_x[i]) > mu * c.f_y[i]) slipIntervals.push({ from: t[i], to: t[i + 1], alpha: 0.12 });
      }
      this.forces = new EJ.Chart(plots, {
        key: "jump-forces", title: "(d) Foot forces f_x, f_y and the friction limit",
        note: `Friction limit |f_x| ≤ μ·f_y with μ = ${mu}; red shading: the foot would slip (${EJ.num(100 * evaluation.slip_fraction, 1)} % of the stance).`,
        xLabel: "t (s)", yLabel: "force (N)",
        series: [
          EJ.boldSeries("f_y (N)", EJ.palette[2]),
          EJ.boldSeries("f_x (N)", EJ.palette[4], { width: 2 }),
          EJ.dashedSeries("+μ·f_y", "#777"),
          EJ.dashedSeries("−μ·f_y", "#777"),
        ],
        data: [t, c.f_y, c.f_x, c.f_y.map((v) => mu * v), c.f_y.map((v) => -mu * v)],
        hooks: { drawClear: [EJ.shadeHook(() => slipIntervals, "#d62728")], draw: [liftoffHook] }, height: 220,
      });
      this.charts.push(this.height, this.spring, this.currents, this.forces);

      side.appendChild(EJ.evaluationTable(result.best));
      this.leg = new LegAnimation(side, trajectory, evaluation, (frame) => this.follow(frame));
    }

    follow(frame) {
      this.current = frame;
      if (frame.index !== null) {
        for (const chart of [this.height, this.currents, this.forces]) chart.setCursorX(frame.t);
      }
      this.spring.redraw();
    }

    destroy() {
      if (this.leg) this.leg.destroy();
      for (const chart of this.charts) chart.destroy();
    }
  };

  /** Key numbers of one simulated jump. */
  EJ.evaluationTable = function evaluationTable(best) {
    const e = best.evaluation;
    const p = e.penalties;
    const rows = [
      ["height h (top of flight)", `${EJ.num(e.height, 4)} m`],
      ["fitness F (Eq. 11)", EJ.num(e.fitness, 4)],
      ["foot clearance h − 2l", `${EJ.num(e.foot_clearance, 4)} m`],
      ["end of stance", e.end_reason],
      ["jump mode (docs/model.md §11)", best.mode || e.mode || "—"],
      ["liftoff time", e.liftoff_time === null ? "—" : `${EJ.num(e.liftoff_time, 4)} s`],
      ["liftoff velocity", e.liftoff_velocity === null ? "—" : `${EJ.num(e.liftoff_velocity, 3)} m/s`],
      ["lowest body height y_min", `${EJ.num(e.y_min, 4)} m`],
      ["slip fraction", `${EJ.num(100 * e.slip_fraction, 1)} %`],
      ["energy used (mechanical, at the gears)", `${EJ.num(e.energy_used, 2)} J`],
      ["electrical energy drawn", `${EJ.num(e.energy_elec, 2)} J = ${EJ.num(e.energy_elec / 3600, 5)} Wh`],
      ["copper loss · peak electrical power", `${EJ.num(e.energy_copper, 2)} J · ${EJ.num(e.power_peak, 1)} W`],
      best.battery ? ["battery", `${EJ.num(1000 * best.battery.mass_kg, 1)} g for ${best.battery.jumps} jumps at ${best.battery.specific_energy_wh_per_kg} Wh/kg`] : null,
      ["penalties f1 slip · f2 knee stop · f3 thigh · f4 shank", `${EJ.num(p.slip, 3)} · ${EJ.num(p.knee_stop, 3)} · ${EJ.num(p.thigh_max, 3)} · ${EJ.num(p.shank_min, 3)}`],
      ["found in", `trial ${best.trial}, generation ${best.generation}`],
    ];
    return h("table", { class: "kv", "data-table": "evaluation" },
      h("tbody", {}, rows.filter(Boolean).map(([k, v]) => h("tr", {}, h("th", { scope: "row" }, k), h("td", { class: "mono" }, v)))));
  };
})();
