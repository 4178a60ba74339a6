// The dashboard page: one state object pushed by the server (server-sent events), drawn as the
// jobs table, the selected job's convergence chart, gains, search box and result, and the workers.
"use strict";

let state = { jobs: [], workers: [] };
let selected = null;      // job id chosen by a click (or the newest job)
let chosenByUser = false;
let chart = null, chartJob = null;
let plotsShownFor = null;

const $ = (id) => document.getElementById(id);
const fmt = (v, digits = 6) => (v === null || v === undefined || !isFinite(v)) ? "-" : Number(v).toPrecision(digits).replace(/\.?0+(e|$)/, "$1");
const time = (ms) => ms ? new Date(ms).toLocaleTimeString([], { hour12: false }) : "-";
const esc = (s) => String(s).replace(/[&<>"]/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;" }[c]));

function connect() {
  const es = new EventSource("/api/events");
  es.addEventListener("state", (ev) => {
    state = JSON.parse(ev.data);
    $("connection").textContent = "live";
    $("connection").className = "badge live";
    render();
  });
  es.onerror = () => {
    $("connection").textContent = "reconnecting";
    $("connection").className = "badge";
  };
}

function render() {
  const jobs = state.jobs.slice().sort((a, b) => (b.submitted_ms - a.submitted_ms) || a.id.localeCompare(b.id));
  if (!chosenByUser || !jobs.some((j) => j.id === selected)) {
    const running = jobs.find((j) => j.state === "running");
    selected = running ? running.id : (jobs[0] ? jobs[0].id : null);
  }
  const running = jobs.filter((j) => j.state === "running").length;
  $("summary").textContent = `${jobs.length} job(s), ${running} running, ${state.workers.length} worker(s)`;
  $("no-jobs").hidden = jobs.length > 0;
  $("jobs").tBodies[0].innerHTML = jobs.map((j) => {
    const frac = j.generations ? Math.min(1, j.generation / j.generations) : 0;
    return `<tr data-job="${esc(j.id)}" class="${j.id === selected ? "selected" : ""}">
      <td><code>${esc(j.id)}</code></td><td>${esc(j.name)}</td>
      <td class="state-${esc(j.state.split(" ")[0])}">${esc(j.state)}</td><td>${esc(j.owner || "-")}</td><td>${esc(j.algorithm)}</td>
      <td><span class="bar"><span style="width:${(100 * frac).toFixed(1)}%"></span></span>
        <span class="gen" data-generation="${j.generation}">${j.generation}/${j.generations}</span></td>
      <td class="num">${fmt(j.best_f)}</td><td class="num">${j.evaluations}</td>
      <td title="${j.submitted_exact ? "submitted" : "first seen running: start estimated from the elapsed time"}">${time(j.submitted_ms)}${j.submitted_exact ? "" : " ~"}</td><td>${time(j.finished_ms)}</td></tr>`;
  }).join("");
  for (const tr of $("jobs").tBodies[0].rows) {
    tr.onclick = () => { selected = tr.dataset.job; chosenByUser = true; render(); };
  }
  $("no-workers").hidden = state.workers.length > 0;
  $("workers").tBodies[0].innerHTML = state.workers.map((w) => `<tr><td>${esc(w.id)}</td><td>${esc(w.host)}</td>
    <td class="num">${w.threads}</td><td class="num">${w.capacity}</td><td class="num">${w.busy}</td>
    <td class="num">${w.evaluated}</td></tr>`).join("");
  renderJob(jobs.find((j) => j.id === selected));
}

function renderJob(j) {
  $("job").hidden = !j;
  if (!j) return;
  $("job-title").textContent = `${j.id} (${j.name})`;
  $("job").dataset.job = j.id;
  $("job").dataset.state = j.state;
  $("job").dataset.generation = j.generation;
  $("job-line").innerHTML = `<span class="state-${esc(j.state.split(" ")[0])}">${esc(j.state)}</span>
    ${esc(j.message)} &middot; ${esc(j.owner || "no owner recorded")} &middot; ${esc(j.algorithm)} &middot; generation <b id="job-generation">${j.generation}</b>/${j.generations}
    &middot; best f <b id="job-best">${fmt(j.best_f)}</b> &middot; ${j.evaluations} evaluations
    &middot; ${fmt(j.evals_per_s, 4)} evals/s &middot; ${fmt(j.elapsed_s, 4)} s`;
  renderChart(j);
  renderGains(j);
  renderBox(j);
  renderResult(j);
}

function renderChart(j) {
  const gens = j.history.map((h) => h[0]);
  const data = [gens, j.history.map((h) => h[1]), j.history.map((h) => h[2]), j.history.map((h) => h[3]),
    j.history.map((h) => h[4])];
  if (!chart || chartJob !== j.id) {
    if (chart) chart.destroy();
    chartJob = j.id;
    const width = Math.max(480, $("chart").parentElement.clientWidth - 20);
    chart = new uPlot({
      width, height: 300,
      scales: { x: { time: false }, f: { distr: 3 }, share: { range: [0, 1] } },
      axes: [
        { label: "generation", incrs: [1, 2, 5, 10, 20, 50, 100, 200, 500, 1000, 2000, 5000] },
        { scale: "f", label: "objective f", size: 70 },
        { scale: "share", side: 1, label: "feasible share", grid: { show: false } },
      ],
      series: [
        { label: "generation" },
        { label: "best feasible f", scale: "f", stroke: "#1f77b4", width: 2 },
        { label: "mean f", scale: "f", stroke: "#ff7f0e", dash: [6, 4] },
        { label: "feasible", scale: "share", stroke: "#2ca02c", value: (u, v) => v == null ? "-" : (100 * v).toFixed(0) + " %" },
        { label: "best infeasible f", scale: "f", stroke: "#c0392b", dash: [2, 3] },
      ],
    }, data, $("chart"));
  } else {
    chart.setData(data);
  }
}

function renderGains(j) {
  // Free parameters named "channel.term", laid out as a channel x term grid.
  const byChannel = new Map(), terms = [];
  j.free_names.forEach((n, i) => {
    const [ch, term] = n.split(".");
    if (!byChannel.has(ch)) byChannel.set(ch, {});
    byChannel.get(ch)[term] = j.best_x[i];
    if (!terms.includes(term)) terms.push(term);
  });
  if (!j.best_x.length) {
    $("gains").innerHTML = `<tr><td class="muted">no candidate evaluated yet</td></tr>`;
    return;
  }
  $("gains").innerHTML = `<tr><th></th>${terms.map((t) => `<th class="num">${esc(t)}</th>`).join("")}</tr>` +
    [...byChannel].map(([ch, v]) => `<tr><th>${esc(ch)}</th>${terms.map((t) => `<td>${fmt(v[t], 4)}</td>`).join("")}</tr>`).join("");
}

function renderBox(j) {
  const lo = j.space_lower || j.box_lower, hi = j.space_upper || j.box_upper;
  if (!lo || !lo.length) { $("box").innerHTML = `<span class="muted">not known yet</span>`; return; }
  $("box").innerHTML = j.free_names.map((n, i) => {
    const span = hi[i] - lo[i] || 1;
    const pct = (v) => (100 * (v - lo[i]) / span).toFixed(1);
    const a = j.box_lower[i] ?? lo[i], b = j.box_upper[i] ?? hi[i];
    const best = j.best_x[i];
    return `<div class="boxrow"><span class="name">${esc(n)}</span><span>${fmt(lo[i], 3)}</span>
      <span class="track"><span class="in" style="left:${pct(a)}%;width:${(pct(b) - pct(a)).toFixed(1)}%"></span>
      ${best === undefined ? "" : `<span class="best" style="left:${pct(best)}%"></span>`}</span>
      <span>${fmt(hi[i], 3)}</span></div>`;
  }).join("");
}

function renderResult(j) {
  const done = j.has_result;
  $("result").hidden = !done;
  if (!done) { plotsShownFor = null; return; }
  $("result-line").textContent = `${j.state}, ${j.reason}, best f = ${fmt(j.result_best_f, 9)}`;
  // The verdict leads the result, as in tunectl's: feasible or not, limit by limit.
  $("verdict").textContent = j.verdict ? `verdict: ${j.verdict}` : "";
  $("verdict").className = j.verdict ? (j.feasible ? "verdict ok" : "verdict bad") : "verdict";
  const per = Array.isArray(j.metrics) ? j.metrics : [];
  const row = (label, get) => `<tr><th>${label}</th>${per.map((m) => `<td class="num">${get(m)}</td>`).join("")}</tr>`;
  const r = (m, k, a) => fmt(m.result ? m.result[k][a] : (m[k] || {})[a], 4);
  $("metrics").innerHTML = per.length ? `<tr><th>scenario</th>${per.map((m) => `<th class="num">${esc(m.scenario || "")}</th>`).join("")}</tr>` +
    row("f", (m) => fmt(m.result ? m.result.f : m.f, 6)) +
    ["x", "y", "z"].map((a) => row(`ITAE ${a}`, (m) => r(m, "itae", a))).join("") +
    ["x", "y", "z"].map((a) => row(`RMS error ${a} [m]`, (m) => r(m, "rms_error_m", a))).join("") +
    ["x", "y", "z"].map((a) => row(`max error ${a} [m]`, (m) => r(m, "max_error_m", a))).join("") : "";
  if (plotsShownFor === j.id) return;
  plotsShownFor = j.id;
  const scenarios = j.scenarios || [];
  if (!j.has_spec || !scenarios.length) {
    $("plots").innerHTML = `<p class="muted">The responses are drawn from the job's specification, which this
      dashboard did not see (it started after the job ended).</p>`;
    $("scenario-pick").innerHTML = "";
    return;
  }
  const show = (k) => {
    const base = `/api/jobs/${encodeURIComponent(j.id)}/plots`;
    $("plots").innerHTML = ["tracking", "path", "errors", "inputs"].map((p) =>
      `<img alt="${p}" data-plot="${p}" src="${base}/${p}.svg?scenario=${k}">`).join("");
  };
  $("scenario-pick").innerHTML = scenarios.length > 1 ? "scenario: " + scenarios.map((s, k) =>
    `<button data-k="${k}">${esc(s)}</button>`).join(" ") : "";
  for (const b of $("scenario-pick").querySelectorAll("button")) b.onclick = () => show(Number(b.dataset.k));
  show(0);
}

connect();
