// moldgen serve: the page. Controls are generated from GET /api/schema (the spec's field
// metadata, the CLI options' source); every change updates the URL (shareable) and, debounced,
// the prediction, the pictures, the 3D moulds and the as-built verdict. Server text is only
// ever set as textContent (never parsed as markup).

const $ = (id) => document.getElementById(id);
const JSON_HEADERS = { "content-type": "application/json" };
const DELAY = { predict: 80, pictures: 250, meshes: 700, verdict: 1500 };
//: the numbers' display rule (the browser test formats the CLI's values the same way)
const fmt = (x) => (typeof x === "number" && isFinite(x) ? x.toFixed(2) : "–");

let schema = null;
let fields = [];
let defaults = {};
let state = {};
let preset = "";
let view3d = null;
const timers = {};
const seq = { predict: 0, pictures: 0, meshes: 0 };
let verdictJob = null;
let verdictEvents = null;

function schedule(what, fn) {
  clearTimeout(timers[what]);
  timers[what] = setTimeout(fn, DELAY[what]);
}

// --- controls --------------------------------------------------------------------------------
function sliderSpan(f) {
  let lo = f.range.lo, hi = f.range.hi;
  const d = Number(f.default);
  if (d > 0 && hi > 100 * d) { lo = Math.max(lo, d / 10); hi = 10 * d; }  // e.g. moduli
  const step = f.type === "int" ? 1 : 10 ** Math.floor(Math.log10((hi - lo) / 1000));
  if (f.range.lo_open && lo === f.range.lo) lo += step;
  if (f.range.hi_open && hi === f.range.hi) hi -= step;
  const digits = Math.max(0, -Math.floor(Math.log10(step)));
  lo = Number((Math.ceil(lo / step) * step).toFixed(digits));
  hi = Number((Math.floor(hi / step) * step).toFixed(digits));
  return { lo, hi, step };
}

function fieldLabel(f) {
  const unit = f.unit ? ` (${f.unit})` : "";
  return `${f.name}${unit}`;
}

function buildControls() {
  const aside = $("controls");
  const groups = {};
  for (const f of fields) {
    if (!groups[f.group]) {
      const fs = document.createElement("fieldset");
      const lg = document.createElement("legend");
      lg.textContent = f.group === "model" ? "model parameters" : `${f.group} (moulds)`;
      fs.appendChild(lg);
      aside.appendChild(fs);
      groups[f.group] = fs;
    }
    const row = document.createElement("div");
    row.className = "field";
    row.id = `row-${f.name}`;
    row.title = `${f.cli}: ${f.help}`;
    const label = document.createElement("label");
    label.textContent = fieldLabel(f);
    label.htmlFor = `f-${f.name}`;
    row.appendChild(label);
    if (f.choices) {
      const sel = document.createElement("select");
      sel.id = `f-${f.name}`;
      for (const c of f.choices) {
        const o = document.createElement("option");
        o.value = o.textContent = c;
        sel.appendChild(o);
      }
      sel.addEventListener("change", () => set(f.name, sel.value));
      row.appendChild(sel);
    } else if (f.type === "bool") {
      const cb = document.createElement("input");
      cb.type = "checkbox";
      cb.id = `f-${f.name}`;
      cb.addEventListener("change", () => set(f.name, cb.checked));
      row.appendChild(cb);
    } else if (f.range) {
      const sp = sliderSpan(f);
      const slider = document.createElement("input");
      slider.type = "range";
      slider.id = `s-${f.name}`;
      slider.min = sp.lo; slider.max = sp.hi; slider.step = sp.step;
      slider.setAttribute("aria-label", f.name);
      const num = document.createElement("input");
      num.type = "number";
      num.id = `f-${f.name}`;
      num.step = "any";
      if (!f.range.lo_open) num.min = f.range.lo;
      if (!f.range.hi_open) num.max = f.range.hi;
      slider.addEventListener("input", () => { num.value = slider.value; set(f.name, Number(slider.value)); });
      num.addEventListener("input", () => {
        if (num.value === "" || !isFinite(Number(num.value))) return;
        slider.value = num.value;
        set(f.name, Number(num.value));
      });
      row.appendChild(slider);
      row.appendChild(num);
    } else {
      const txt = document.createElement("input");
      txt.type = "text";
      txt.id = `f-${f.name}`;
      txt.placeholder = f.default_doc || "";
      txt.addEventListener("change", () => set(f.name, txt.value));
      row.appendChild(txt);
    }
    groups[f.group].appendChild(row);
  }
}

function showState() {
  for (const f of fields) {
    const el = $(`f-${f.name}`);
    if (!el) continue;
    if (f.type === "bool") el.checked = !!state[f.name];
    else el.value = state[f.name];
    const sl = $(`s-${f.name}`);
    if (sl) sl.value = state[f.name];
  }
  $("preset").value = preset;
}

// --- state <-> URL -----------------------------------------------------------------------------
function base() {
  return { ...defaults, ...(preset ? schema.templates[preset] : {}) };
}

function body() {
  const b = {};
  for (const f of fields) {
    if (f.name === "name" && !state.name) continue;
    b[f.name] = state[f.name];
  }
  return b;
}

function query() {
  const q = new URLSearchParams();
  for (const [k, v] of Object.entries(body())) q.set(k, String(v));
  return q.toString();
}

function writeURL() {
  const q = new URLSearchParams();
  if (preset) q.set("preset", preset);
  const b = base();
  for (const f of fields) {
    if (state[f.name] !== b[f.name]) q.set(f.name, String(state[f.name]));
  }
  const s = q.toString();
  history.replaceState(null, "", s ? `?${s}` : location.pathname);
}

function readURL() {
  const q = new URLSearchParams(location.search);
  preset = schema.templates[q.get("preset")] ? q.get("preset") : "";
  state = base();
  for (const f of fields) {
    if (!q.has(f.name)) continue;
    const v = q.get(f.name);
    state[f.name] = f.type === "float" || f.type === "int" ? Number(v)
      : f.type === "bool" ? v === "true" : v;
  }
}

function set(name, value) {
  state[name] = value;  // a changed preset keeps its name, as `--template T --theta X` does
  writeURL();
  changed();
}

function changed() {
  schedule("predict", predict);
  schedule("pictures", pictures);
  schedule("meshes", meshes);
  cancelVerdict("design changed");
  schedule("verdict", startVerdict);
}

// --- predict, pictures, meshes ------------------------------------------------------------------
async function api(path, options = {}) {
  const r = await fetch(path, options);
  if (r.ok) return r;
  let msg = `${r.status} ${r.statusText}`;
  let param = null;
  try { const e = await r.json(); msg = e.error || msg; param = e.param; } catch (_) { /* not JSON */ }
  const err = new Error(msg);
  err.param = param;
  err.status = r.status;
  throw err;
}

function showError(err) {
  const box = $("error");
  for (const el of document.querySelectorAll(".field.bad")) el.classList.remove("bad");
  if (!err) { box.hidden = true; box.textContent = ""; return; }
  box.hidden = false;
  box.textContent = err.message;
  const f = fields.find((x) => x.cli === err.param || x.name === err.param);
  if (f) $(`row-${f.name}`).classList.add("bad");
}

// The headline first: the as-built 4 mL point alone and its stability (POST /api/headline, ~0.1-
// 0.3 s of FE) while the whole prediction (the working point, the plate block, the warnings)
// runs; both carry the same phi (none where the dome is left before 4 mL), so #phi does not
// change when the prediction arrives.
let predictedSeq = 0;

async function headline(n, req, q) {
  try {
    const h = await (await api("/api/headline", req)).json();
    if (n !== seq.predict || predictedSeq === n) return;  // newer, or the prediction is here
    showError(null);
    $("phi").textContent = fmt(h.phi_deg);
    $("dome").textContent = fmt(h.dome_height_mm);
    $("cavity").textContent = fmt(h.cavity_volume_ml);
    const c = h.condition || {};
    const f = h.fold;
    $("model-note").textContent = (f
      ? `as built (section FE): no dome at ${c.label} -- the dome is left for the n = ${f.n} mode at ${fmt(f.pressure_kpa)} kPa, ${fmt(f.input_volume_ml)} mL; `
      : `as built (section FE) at ${c.label}, ${fmt(c.pressure_kpa)} kPa (a stable dome); `)
      + "working point: computing…";
    $("plate-note").textContent = "";
    $("warnings").replaceChildren();
    document.body.dataset.headline = q;
  } catch (_) { /* the whole prediction's answer reports it */ }
}

async function predict() {
  const n = ++seq.predict;
  const req = { method: "POST", headers: JSON_HEADERS, body: JSON.stringify(body()) };
  const q = query();  // the design asked for (the state may move on before the answers)
  headline(n, req, q);
  try {
    const r = await api("/api/predict", req);
    const p = await r.json();
    if (n !== seq.predict) return;  // a newer request is under way
    predictedSeq = n;
    showError(null);
    $("phi").textContent = fmt(p.phi_deg);
    $("dome").textContent = fmt(p.dome_height_mm);
    $("cavity").textContent = fmt(p.cavity_volume_ml);
    const c = p.condition || {};
    const w = p.working || {};
    const work = w.reached
      ? `working ${fmt(w.pressure_kpa)} kPa: φ ${fmt(w.phi_deg)}°`
      : `working pressure ${fmt(w.working_pressure_kpa)} kPa beyond the envelope (ends at ${fmt(w.pressure_kpa)} kPa, ${w.limited_by}; φ ${fmt(w.phi_deg)}° there)`;
    $("model-note").textContent = `as built (section FE) at ${c.label}, ${fmt(c.pressure_kpa)} kPa; ${work}`;
    const plate = p.plate || {};
    const tiers = Object.entries(plate.tiers || {}).map(([t, v]) => (v.valid
      ? `${t === "thin" ? "thin film" : t} φ ${fmt(plate[`phi_deg_${t}`])}°`
      : `${t === "thin" ? "thin film" : t} not applicable`));
    const pn = $("plate-note");
    pn.textContent = `${plate.label}, misfit ${plate.profile}: ${tiers.join("; ")}`;
    pn.title = [plate.validity, ...Object.entries(plate.tiers || {}).filter(([, v]) => !v.valid)
      .map(([t, v]) => `${t}: ${v.reasons.join("; ")}`)].join("\n");
    const anyValid = Object.values(plate.tiers || {}).some((v) => v.valid);
    const shown = [...(p.warnings || []), ...(anyValid ? (plate.warnings || []).map((x) => `plate model: ${x}`) : [])];
    const ul = $("warnings");
    ul.replaceChildren(...shown.map((w) => {
      const li = document.createElement("li");
      li.textContent = w;
      return li;
    }));
    document.body.dataset.predicted = q;
  } catch (err) {
    if (n !== seq.predict) return;
    predictedSeq = n;
    showError(err);
    for (const id of ["phi", "dome", "cavity"]) $(id).textContent = "–";
  }
}

function pictures() {
  const q = query();
  $("pic-profile").src = `/api/picture/profile?${q}`;
  $("pic-layout").src = `/api/picture/layout?${q}`;
}

async function meshes() {
  if (!view3d) return;
  const n = ++seq.meshes;
  const q = query();
  const note = $("view3d-note");
  note.textContent = "building the moulds…";
  try {
    const parts = await (await api(`/api/parts?${q}`)).json();
    const loaded = [];
    for (const p of parts.parts) {
      const buf = await (await api(`/api/mesh/${p.part}?${q}`)).arrayBuffer();
      if (n !== seq.meshes) return;
      loaded.push({ part: p.part, key: p.key, stl: buf });
    }
    view3d.show(loaded);
    note.textContent = loaded.map((p) => p.key).join(" · ");
  } catch (err) {
    if (n === seq.meshes) note.textContent = `no moulds: ${err.message}`;
  }
}

// --- the as-built verdict (a background run) ------------------------------------------------------
function cancelVerdict(why) {
  clearTimeout(timers.verdict);
  if (verdictEvents) { verdictEvents.close(); verdictEvents = null; }
  if (verdictJob) {
    fetch(`/api/simulate/${verdictJob}`, { method: "DELETE" }).catch(() => {});
    verdictJob = null;
    const v = $("verdict");
    v.dataset.state = "cancelled";
    v.textContent = why;
  }
  $("verdict-progress").value = 0;
}

async function startVerdict() {
  cancelVerdict("restarting");
  const v = $("verdict");
  v.dataset.state = "running";
  v.textContent = "running the section FE of the moulds as built…";
  try {
    const r = await api("/api/simulate", {
      method: "POST", headers: JSON_HEADERS, body: JSON.stringify({ kind: "as_built", ...body() }),
    });
    const job = await r.json();
    verdictJob = job.id;
    if (job.state !== "running") { showVerdict(job); return; }
    verdictEvents = new EventSource(job.events);
    verdictEvents.onmessage = (e) => {
      const s = JSON.parse(e.data);
      if (s.id !== verdictJob) return;
      $("verdict-progress").value = s.progress;
      if (s.state !== "running") {
        verdictEvents.close();
        verdictEvents = null;
        showVerdict(s);
      }
    };
  } catch (err) {
    v.dataset.state = "error";
    v.textContent = err.message;
  }
}

function cell(tag, text, cls) {
  const c = document.createElement(tag);
  c.textContent = text;
  if (cls) c.className = cls;
  return c;
}

function showVerdict(s) {
  const v = $("verdict");
  verdictJob = null;
  v.dataset.state = s.state;
  $("verdict-progress").value = s.state === "done" ? 1 : 0;
  if (s.state !== "done") { v.textContent = s.error || s.state; return; }
  const a = s.result;
  const face = document.createElement("div");
  face.append("convex face: ",
    cell("span", a.convex_face, `face-${a.convex_face}`),
    a.convex_face === "top" ? " (domes the paper's way)" : " (domes OPPOSITE to the paper's way)");
  const env = a.envelope || {};
  const envText = cell("div", `envelope: up to ${fmt(env.max_pressure_kpa)} kPa, ${fmt(env.max_input_volume_ml)} mL — ${env.limited_by || ""}`);
  const table = document.createElement("table");
  const head = document.createElement("tr");
  for (const h of ["point", "V_in mL", "P kPa", "φ °", "dome mm", "cavity mL"]) head.appendChild(cell("th", h));
  table.appendChild(head);
  for (const p of a.points || []) {
    const tr = document.createElement("tr");
    tr.append(cell("td", p.label), cell("td", fmt(p.input_volume_ml)), cell("td", fmt(p.pressure_kpa)),
      cell("td", fmt(p.phi_deg)), cell("td", fmt(p.dome_height_mm)), cell("td", fmt(p.cavity_volume_ml)));
    table.appendChild(tr);
  }
  v.replaceChildren(face, envText, table, cell("div", `${a.model} · ${fmt(s.elapsed_s)} s`, "status"));
}

// --- download --------------------------------------------------------------------------------------
async function download() {
  const btn = $("download");
  const status = $("download-status");
  btn.disabled = true;
  status.textContent = "building…";
  try {
    const r = await api("/api/build", { method: "POST", headers: JSON_HEADERS, body: JSON.stringify(body()) });
    const blob = await r.blob();
    const m = /filename="([^"]+)"/.exec(r.headers.get("content-disposition") || "");
    const a = document.createElement("a");
    a.href = URL.createObjectURL(blob);
    a.download = m ? m[1] : "moulds.zip";
    document.body.appendChild(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(a.href), 10000);
    status.textContent = `${a.download} (${(blob.size / 1024).toFixed(0)} KiB)`;
  } catch (err) {
    status.textContent = "";
    showError(err);
  } finally {
    btn.disabled = false;
  }
}

// --- start -------------------------------------------------------------------------------------------
async function init() {
  schema = await (await api("/api/schema")).json();
  fields = schema.fields;
  defaults = Object.fromEntries(fields.map((f) => [f.name, f.default]));
  const sel = $("preset");
  for (const t of Object.keys(schema.templates)) {
    const o = document.createElement("option");
    o.value = o.textContent = t;
    sel.appendChild(o);
  }
  sel.addEventListener("change", () => { preset = sel.value; state = base(); showState(); writeURL(); changed(); });
  $("reset").addEventListener("click", () => { state = base(); showState(); writeURL(); changed(); });
  $("download").addEventListener("click", download);
  $("verdict-run").addEventListener("click", startVerdict);
  $("verdict-cancel").addEventListener("click", () => cancelVerdict("cancelled"));
  buildControls();
  readURL();
  showState();
  try {
    const mod = await import("/static/view3d.js");
    view3d = mod.create($("view3d"));
  } catch (err) {
    $("view3d-note").textContent = `no 3D view: ${err.message}`;
  }
  changed();
  document.body.dataset.ready = "1";
}

init().catch((err) => showError(err));
