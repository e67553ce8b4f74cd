// evojump dashboard — charts: a thin layer over the vendored uPlot.
//
// Every chart is a <figure class="chart"> whose data attributes say what it drew, so a test
// (or a curious person) can check it without reading pixels by eye: data-rendered="1" once
// uPlot has drawn, data-series = series drawn, data-points = non-null values, and
// data-ink = coloured (non-grey) pixels on the canvas, which is 0 when only axes and grid
// were drawn.
"use strict";

(function () {
  const EJ = window.EJ;
  const { h } = EJ;

  /** Colours (Tableau 10): distinct, readable on white. */
  EJ.palette = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"];

  /** `#rrggbb` → `rgba(r, g, b, alpha)`. */
  EJ.alpha = function alpha(hex, a) {
    const n = parseInt(hex.slice(1), 16);
    return `rgba(${(n >> 16) & 255}, ${(n >> 8) & 255}, ${n & 255}, ${a})`;
  };

  /** Count coloured pixels (saturation > 60 of 255, visible) — grey axes and grid do not count. */
  function colouredPixels(canvas) {
    const context = canvas.getContext("2d");
    if (!canvas.width || !canvas.height) return 0;
    const pixels = context.getImageData(0, 0, canvas.width, canvas.height).data;
    let count = 0;
    for (let i = 0; i < pixels.length; i += 8) {
      if (pixels[i + 3] < 24) continue;
      const r = pixels[i], g = pixels[i + 1], b = pixels[i + 2];
      if (Math.max(r, g, b) - Math.min(r, g, b) > 60) count++;
    }
    return count * 2;
  }

  function countPoints(data, mode) {
    let points = 0;
    if (mode === 2) {
      for (const facet of data.slice(1)) if (facet) points += facet[0].length;
      return points;
    }
    for (const column of data.slice(1)) for (const v of column) if (v !== null && v !== undefined) points++;
    return points;
  }

  /**
   * A chart in `parent`. `options`: key (data-chart), title, note (caption text or nodes),
   * xLabel, yLabel, series (after x), data, bands, mode (1 or 2), height, hooks, scales,
   * legend (default true), xTime (false), xIntegers (false: an x that only takes whole values,
   * generations or evaluations, gets ticks at whole numbers only).
   */
  /** Tick spacings for a whole-valued axis: 1, 2, 5, 10, 20, 50, … (uPlot picks the smallest
   * that leaves room for the labels; its default spacings include 2.5 and 0.5). */
  const INTEGER_STEPS = [];
  for (let scale = 1; scale <= 1e12; scale *= 10) INTEGER_STEPS.push(scale, 2 * scale, 5 * scale);

  EJ.Chart = class Chart {
    constructor(parent, options) {
      this.options = options;
      this.plot = h("div", { class: "plot" });
      this.figure = h(
        "figure",
        { class: "chart", "data-chart": options.key, "data-rendered": "0", "data-ink": "0", "data-series": "0", "data-points": "0" },
        h("figcaption", {}, h("h3", {}, options.title), options.note ? h("p", { class: "note" }, options.note) : null),
        this.plot,
      );
      parent.appendChild(this.figure);
      this.data = options.data;
      this.uplot = null;
      this.measureTimer = null;
      this.build();
      this.resizeObserver = new ResizeObserver(() => this.resize());
      this.resizeObserver.observe(this.plot);
    }

    width() {
      return Math.max(280, Math.floor(this.plot.clientWidth || this.figure.clientWidth || 600));
    }

    build() {
      const o = this.options;
      const opts = {
        width: this.width(),
        height: o.height || 260,
        mode: o.mode || 1,
        pxAlign: 0,
        scales: Object.assign({ x: { time: false } }, o.scales || {}),
        axes: [
          Object.assign(
            { label: o.xLabel, labelSize: 20, size: 36, stroke: "#333", grid: { stroke: "rgba(0,0,0,0.07)" } },
            o.xIntegers ? { incrs: INTEGER_STEPS } : {},
          ),
          { label: o.yLabel, labelSize: 20, size: 56, stroke: "#333", grid: { stroke: "rgba(0,0,0,0.07)" } },
        ],
        series: [o.mode === 2 ? {} : { label: o.xLabel || "x" }].concat(o.series),
        bands: o.bands || [],
        legend: { show: o.legend !== false, live: o.mode !== 2 },
        cursor: o.mode === 2 ? { show: false } : { points: { size: 6 }, drag: { x: true, y: false } },
        hooks: Object.assign({}, o.hooks || {}),
      };
      const drawHooks = (opts.hooks.draw || []).slice();
      // Measure after the first draw and after new data, not on every cursor redraw.
      this.needsMeasure = true;
      drawHooks.push(() => {
        if (this.needsMeasure) this.scheduleMeasure();
      });
      opts.hooks.draw = drawHooks;
      this.uplot = new uPlot(opts, this.data, this.plot);
    }

    scheduleMeasure() {
      clearTimeout(this.measureTimer);
      this.measureTimer = setTimeout(() => {
        if (!this.uplot) return;
        this.needsMeasure = false;
        const figure = this.figure;
        figure.dataset.ink = String(colouredPixels(this.uplot.ctx.canvas));
        figure.dataset.series = String(this.options.series.filter((s) => s.show !== false).length);
        figure.dataset.points = String(countPoints(this.data, this.options.mode));
        figure.dataset.rendered = "1";
      }, 30);
    }

    setData(data, resetScales = true) {
      this.data = data;
      this.needsMeasure = true;
      if (this.uplot) this.uplot.setData(data, resetScales);
    }

    /** Point the cursor (and so the legend) at x = value. */
    setCursorX(value) {
      const u = this.uplot;
      if (!u || this.options.mode === 2) return;
      const xs = this.data[0];
      if (!xs.length) return;
      let index = 0;
      while (index + 1 < xs.length && xs[index + 1] <= value) index++;
      const y = this.data[1][index];
      u.setCursor({ left: u.valToPos(xs[index], "x"), top: y === null ? 0 : u.valToPos(y, this.options.series[0].scale || "y") });
    }

    redraw() {
      if (this.uplot) this.uplot.redraw(false, false);
    }

    resize() {
      if (!this.uplot) return;
      const width = this.width();
      if (Math.abs(width - this.uplot.width) > 2) this.uplot.setSize({ width, height: this.uplot.height });
    }

    destroy() {
      clearTimeout(this.measureTimer);
      if (this.resizeObserver) this.resizeObserver.disconnect();
      if (this.uplot) this.uplot.destroy();
      this.uplot = null;
    }
  };

  // ---- series and hooks ---------------------------------------------------------------------

  /** A faint line (one trial among many), kept out of the legend. */
  EJ.faintSeries = function faintSeries(label, color) {
    return { label, stroke: EJ.alpha(color, 0.28), width: 1, class: "legend-hidden", points: { show: false }, spanGaps: false };
  };

  /** A bold line. */
  EJ.boldSeries = function boldSeries(label, color, extra) {
    return Object.assign({ label, stroke: color, width: 2.5, points: { show: false } }, extra || {});
  };

  /** The edge of an IQR band (thin, out of the legend). */
  EJ.edgeSeries = function edgeSeries(label, color) {
    return { label, stroke: EJ.alpha(color, 0.45), width: 1, class: "legend-hidden", points: { show: false } };
  };

  /** A dashed reference line (γ_min, friction limit, …). */
  EJ.dashedSeries = function dashedSeries(label, color, extra) {
    return Object.assign({ label, stroke: color, width: 1.5, dash: [6, 4], points: { show: false } }, extra || {});
  };

  /** A drawClear hook that shades x-intervals: `intervals()` → [{from, to, alpha}]. */
  EJ.shadeHook = function shadeHook(intervals, color) {
    return (u) => {
      const { left, top, width, height } = u.bbox;
      const context = u.ctx;
      context.save();
      context.beginPath();
      context.rect(left, top, width, height);
      context.clip();
      for (const { from, to, alpha } of intervals()) {
        const x0 = u.valToPos(from, "x", true);
        const x1 = u.valToPos(to, "x", true);
        context.fillStyle = EJ.alpha(color, alpha);
        context.fillRect(Math.min(x0, x1), top, Math.abs(x1 - x0), height);
      }
      context.restore();
    };
  };

  /** A draw hook with a vertical marker line at x = `where()` (null: none) and a label. */
  EJ.vlineHook = function vlineHook(where, color, label) {
    return (u) => {
      const x = where();
      if (x === null || x === undefined) return;
      const px = u.valToPos(x, "x", true);
      const { top, height, left, width } = u.bbox;
      if (px < left || px > left + width) return;
      const context = u.ctx;
      context.save();
      context.strokeStyle = color;
      context.setLineDash([4, 3]);
      context.lineWidth = 1.5 * devicePixelRatio;
      context.beginPath();
      context.moveTo(px, top);
      context.lineTo(px, top + height);
      context.stroke();
      if (label) {
        context.fillStyle = color;
        context.font = `${11 * devicePixelRatio}px system-ui, sans-serif`;
        // Left of the line when there is no room on its right.
        const textWidth = context.measureText(label).width;
        const onRight = px + 4 * devicePixelRatio + textWidth < left + width;
        context.textAlign = onRight ? "left" : "right";
        context.fillText(label, onRight ? px + 4 * devicePixelRatio : px - 4 * devicePixelRatio, top + 12 * devicePixelRatio);
      }
      context.restore();
    };
  };

  /** A draw hook with a dot at (x, y) = `where()` in the scales of series 1 (mode 2). */
  EJ.dotHook = function dotHook(where, color) {
    return (u) => {
      const point = where();
      if (!point) return;
      const scaleX = u.series[1].facets ? u.series[1].facets[0].scale : "x";
      const scaleY = u.series[1].facets ? u.series[1].facets[1].scale : "y";
      const px = u.valToPos(point[0], scaleX, true);
      const py = u.valToPos(point[1], scaleY, true);
      const context = u.ctx;
      context.save();
      context.fillStyle = color;
      context.strokeStyle = "#fff";
      context.lineWidth = 2 * devicePixelRatio;
      context.beginPath();
      context.arc(px, py, 5 * devicePixelRatio, 0, 2 * Math.PI);
      context.fill();
      context.stroke();
      context.restore();
    };
  };

  /** Intervals where mode == explore, as fractions of trials, for the diversity shading. */
  EJ.exploreIntervals = function exploreIntervals(generations, explore, total) {
    const intervals = [];
    for (let i = 0; i < generations.length; i++) {
      if (!explore[i]) continue;
      const k = generations[i];
      // Mode at k is chosen for breeding k + 1: shade [k, k + 1).
      intervals.push({ from: k, to: k + 1, alpha: 0.08 + 0.3 * (explore[i] / Math.max(1, total[i])) });
    }
    return intervals;
  };
})();
