// evojump dashboard — DOM building, formatting, statistics and the API client.
//
// Every string that comes from the API (job names above all) reaches the page through
// textContent or setAttribute, never through innerHTML: `h()` below is the only way this
// dashboard builds elements.
"use strict";

(function () {
  const EJ = (window.EJ = window.EJ || {});

  /** Append children (strings become text nodes; null/false are skipped; arrays flatten). */
  function append(parent, children) {
    for (const child of children) {
      if (child === null || child === undefined || child === false) continue;
      if (Array.isArray(child)) append(parent, child);
      else if (child instanceof Node) parent.appendChild(child);
      else parent.appendChild(document.createTextNode(String(child)));
    }
    return parent;
  }

  /** Links may only point into this app or this origin. */
  function safeHref(value) {
    const text = String(value);
    return text.startsWith("#") || (text.startsWith("/") && !text.startsWith("//")) ? text : "#/";
  }

  function setAttributes(element, attrs) {
    for (const [key, value] of Object.entries(attrs || {})) {
      if (value === null || value === undefined || value === false) continue;
      if (key.startsWith("on") && typeof value === "function") {
        element.addEventListener(key.slice(2), value);
      } else if (key === "class") {
        element.setAttribute("class", value);
      } else if (key === "text") {
        element.textContent = String(value);
      } else if (key === "href") {
        element.setAttribute("href", safeHref(value));
      } else if (key === "value") {
        element.value = value;
      } else if (key === "checked" || key === "disabled" || key === "selected") {
        element[key] = Boolean(value);
      } else {
        element.setAttribute(key, value === true ? "" : String(value));
      }
    }
  }

  /** `h("a", {href: "#/", class: "x"}, "text", child…)` → an HTML element. */
  EJ.h = function h(tag, attrs, ...children) {
    const element = document.createElement(tag);
    setAttributes(element, attrs);
    return append(element, children);
  };

  const SVG_NS = "http://www.w3.org/2000/svg";
  /** The same for SVG elements. */
  EJ.s = function s(tag, attrs, ...children) {
    const element = document.createElementNS(SVG_NS, tag);
    setAttributes(element, attrs);
    return append(element, children);
  };

  /** Replace an element's children. */
  EJ.replace = function replace(parent, ...children) {
    parent.replaceChildren();
    return append(parent, children);
  };

  // ---- formatting -------------------------------------------------------------------------

  /** A number with `digits` decimals, or "—" when missing. */
  EJ.num = function num(value, digits = 3) {
    if (value === null || value === undefined || !Number.isFinite(value)) return "—";
    return value.toFixed(digits);
  };

  /** An integer with thin-space thousands. */
  EJ.int = function int(value) {
    if (value === null || value === undefined || !Number.isFinite(value)) return "—";
    return Math.round(value).toLocaleString("en-US").replace(/,/g, "\u2009");
  };

  /** A p-value: 3 significant digits, "< 0.0001" below that. */
  EJ.pValue = function pValue(p) {
    if (p === null || p === undefined || !Number.isFinite(p)) return "—";
    if (p < 1e-4) return "< 0.0001";
    return p.toPrecision(3);
  };

  /** RFC 3339 → local "YYYY-MM-DD HH:MM:SS". */
  EJ.time = function time(text) {
    if (!text) return "—";
    const date = new Date(text);
    if (Number.isNaN(date.getTime())) return String(text);
    const pad = (n) => String(n).padStart(2, "0");
    return (
      `${date.getFullYear()}-${pad(date.getMonth() + 1)}-${pad(date.getDate())} ` +
      `${pad(date.getHours())}:${pad(date.getMinutes())}:${pad(date.getSeconds())}`
    );
  };

  /** RFC 3339 → a date line and a time line (for narrow table cells). */
  EJ.timeLines = function timeLines(text) {
    const full = EJ.time(text);
    const [date, clock] = full.split(" ");
    if (!clock) return full;
    return [EJ.h("span", { class: "date" }, date), EJ.h("span", { class: "clock" }, clock)];
  };

  /** Seconds → "1 h 02 min", "3 min 05 s", "12 s". */
  EJ.duration = function duration(seconds) {
    if (seconds === null || seconds === undefined || !Number.isFinite(seconds)) return "—";
    const s = Math.max(0, Math.round(seconds));
    if (s >= 3600) return `${Math.floor(s / 3600)} h ${String(Math.floor((s % 3600) / 60)).padStart(2, "0")} min`;
    if (s >= 60) return `${Math.floor(s / 60)} min ${String(s % 60).padStart(2, "0")} s`;
    return `${s} s`;
  };

  /** Display names of gene and trajectory symbols (the paper's notation). */
  const SYMBOLS = {
    y_b0: "y_b0", x_f0: "x_f0", rho: "ρ", n_h: "n_h", n_k: "n_k", K_t: "K_t", K_s: "K_s",
  };
  EJ.symbol = function symbol(name) {
    return SYMBOLS[name] || name;
  };

  /** What each gene means (for the genome table). */
  EJ.geneMeaning = function geneMeaning(name) {
    if (name === "y_b0") return "initial body height";
    if (name === "x_f0") return "foot position";
    if (name === "rho") return "hip SEA (1) or rigid hip (0)";
    if (name === "n_h") return "hip gear ratio";
    if (name === "n_k") return "knee gear ratio";
    if (name === "K_t") return "hip (thigh) spring stiffness";
    if (name === "K_s") return "knee (shank) spring stiffness";
    let match = /^i_([hk])(\d+)$/.exec(name);
    if (match) return `${match[1] === "h" ? "hip" : "knee"} current, step ${match[2]}`;
    match = /^t_([hk])(\d+)$/.exec(name);
    if (match) return `${match[1] === "h" ? "hip" : "knee"} time stamp ${match[2]}`;
    return "";
  };

  // ---- statistics (the server's definitions: type-7 quantiles) ----------------------------

  /** Linear-interpolation quantile of sorted numbers (R/NumPy type 7, as src/stats.rs). */
  EJ.quantileSorted = function quantileSorted(sorted, q) {
    if (sorted.length === 0) return null;
    const position = q * (sorted.length - 1);
    const below = Math.floor(position);
    const above = Math.ceil(position);
    return sorted[below] + (sorted[above] - sorted[below]) * (position - below);
  };

  /** Median and quartiles of numbers (nulls ignored), or null when there are none. */
  EJ.quartiles = function quartiles(values) {
    const sorted = values.filter((v) => v !== null && Number.isFinite(v)).sort((a, b) => a - b);
    if (sorted.length === 0) return null;
    return {
      q1: EJ.quantileSorted(sorted, 0.25),
      median: EJ.quantileSorted(sorted, 0.5),
      q3: EJ.quantileSorted(sorted, 0.75),
      count: sorted.length,
    };
  };

  // ---- the API ----------------------------------------------------------------------------

  const TOKEN_KEY = "evojump.token";
  EJ.token = {
    get() {
      try {
        return window.localStorage.getItem(TOKEN_KEY) || "";
      } catch (_) {
        return "";
      }
    },
    set(value) {
      try {
        if (value) window.localStorage.setItem(TOKEN_KEY, value);
        else window.localStorage.removeItem(TOKEN_KEY);
      } catch (_) {
        /* storage disabled: the token lasts for this page only */
      }
    },
  };

  /** An error answer of the API: `{"error": {"code", "message", "field"}}`. */
  class ApiError extends Error {
    constructor(status, code, message, field) {
      super(message);
      this.status = status;
      this.code = code;
      this.field = field || null;
    }
  }
  EJ.ApiError = ApiError;

  async function request(method, path, body) {
    const headers = { Accept: "application/json" };
    if (body !== undefined) headers["Content-Type"] = "application/json";
    if (method !== "GET") {
      const token = EJ.token.get();
      if (token) headers.Authorization = `Bearer ${token}`;
    }
    let response;
    try {
      response = await fetch(path, {
        method,
        headers,
        body: body === undefined ? undefined : JSON.stringify(body),
        cache: "no-store",
      });
    } catch (error) {
      throw new ApiError(0, "network", `the server did not answer (${error.message})`, null);
    }
    const text = await response.text();
    let json = null;
    try {
      json = text ? JSON.parse(text) : null;
    } catch (_) {
      json = null;
    }
    if (!response.ok) {
      const detail = json && json.error ? json.error : {};
      throw new ApiError(
        response.status,
        detail.code || `http_${response.status}`,
        detail.message || `${method} ${path} answered ${response.status}`,
        detail.field,
      );
    }
    return json;
  }

  EJ.api = {
    get: (path) => request("GET", path),
    post: (path, body) => request("POST", path, body),
  };

  /** Run `task` over `items` with at most `limit` at once; results in order. */
  EJ.mapLimit = async function mapLimit(items, limit, task) {
    const results = new Array(items.length);
    let next = 0;
    async function lane() {
      while (next < items.length) {
        const index = next++;
        results[index] = await task(items[index], index);
      }
    }
    await Promise.all(Array.from({ length: Math.min(limit, items.length) }, lane));
    return results;
  };

  /** A status badge. */
  /**
   * What a job's row or header shows of its problem: the preset as a pill, unless the job's
   * name already is the preset's (the default name), and the summary without its leading
   * preset name, which the name or the pill then says once.
   */
  EJ.presetPill = function presetPill(job) {
    if (!job.preset) return EJ.h("span", { class: "preset custom" }, "custom");
    return job.name === job.preset ? null : EJ.h("span", { class: "preset" }, job.preset);
  };
  EJ.summaryAfterPreset = function summaryAfterPreset(job) {
    const prefix = job.preset ? `${job.preset}; ` : null;
    return prefix && job.summary.startsWith(prefix) ? job.summary.slice(prefix.length) : job.summary;
  };

  /** The summary without its leading preset name when the job's name is that name (for rows
   * that show the name, from answers such as /compare's that carry no `preset`). */
  EJ.summaryAfterName = function summaryAfterName(job) {
    const prefix = `${job.name}; `;
    return job.summary.startsWith(prefix) ? job.summary.slice(prefix.length) : job.summary;
  };

  EJ.badge = function badge(status) {
    return EJ.h("span", { class: `badge badge-${String(status)}` }, String(status));
  };

  /** A progress bar for a fraction in [0, 1], with its label under the bar. */
  EJ.progressBar = function progressBar(fraction, label) {
    const percent = Math.max(0, Math.min(1, Number(fraction) || 0)) * 100;
    const fill = EJ.h("span", { class: "progress-fill" });
    fill.style.width = `${percent.toFixed(1)}%`;
    const text = label || `${percent.toFixed(0)} %`;
    return EJ.h(
      "span",
      { class: "progress" },
      EJ.h(
        "span",
        {
          class: "progress-bar",
          role: "progressbar",
          "aria-valuemin": "0",
          "aria-valuemax": "100",
          "aria-valuenow": percent.toFixed(0),
          "aria-valuetext": text,
        },
        fill,
      ),
      EJ.h("span", { class: "progress-text" }, text),
    );
  };

  /** Terminal job statuses: nothing changes any more. */
  EJ.isFinished = function isFinished(status) {
    return status === "done" || status === "cancelled" || status === "failed";
  };
})();
