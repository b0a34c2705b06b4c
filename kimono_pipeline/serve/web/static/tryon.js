// Try-on page: body measurements -> POST /api/tryon -> the fitted, texture-corrected kimono.
// window.tryon exposes what the browser test reads: updates, the last latency (ms, from the
// changed measurement to the new mesh drawn), the mesh's bounding box (m), the table, errors.
import { GLTFLoader } from "three/addons/loaders/GLTFLoader.js";
import { makeViewer, afterPaint } from "./viewer.js";

const state = (window.tryon = { updates: 0, lastLatencyMs: null, latencies: [], bbox: null, table: null, errors: [] });
const v = makeViewer(document.getElementById("view"));
const { THREE } = v;
const loader = new GLTFLoader();
const status = document.getElementById("status");
const form = document.getElementById("body");
const patternSel = document.getElementById("pattern");
const corrected = document.getElementById("corrected");
let limits, mesh = null, inflight = false, queued = null;
const textures = {};
const LABELS = { height: "height", bust: "bust", waist: "waist", hip: "hip", yuki: "yuki (measured)", neck: "neck girth" };

function say(text, bad = false) { status.textContent = text; status.className = bad ? "error" : ""; }

function texture(pattern) {
  if (!textures[pattern]) {
    const t = new THREE.TextureLoader().load(`/api/bolt/${pattern}.png`, () => v.render());
    t.wrapS = t.wrapT = THREE.RepeatWrapping;
    t.colorSpace = THREE.SRGBColorSpace;
    t.flipY = false; // the glb's t is -v: the bolt's v runs up the image
    // sharp at grazing angles on a GPU; on CPU-only WebGL each sample costs (see viewer.js)
    t.anisotropy = v.stats.software ? 1 : v.renderer.capabilities.getMaxAnisotropy();
    const [w, h] = limits.tile_cm[pattern];
    t.repeat.set(1 / w, 1 / h);
    textures[pattern] = t;
  }
  const t = textures[pattern];
  t.channel = corrected.checked ? 0 : 1; // TEXCOORD_0 corrected, TEXCOORD_1 as the library has it
  return t;
}

function applyMaterial(draw = true) {
  if (!mesh) return;
  const map = texture(patternSel.value);
  const key = `${patternSel.value}/${map.channel}`;
  if (mesh.material.userData.key !== key) { // a new shader only when the map or its UV set changes
    mesh.material.map = map;
    mesh.material.userData.key = key;
    mesh.material.needsUpdate = true;
  }
  if (draw) v.render();
}

function buildForm() {
  for (const k of limits.order) {
    const m = limits.measurements[k];
    const [lo, hi] = m.accepted;
    const value = m.default ?? Math.round((lo + hi) / 2);
    const div = document.createElement("div");
    div.className = "m";
    const optional = !m.required;
    const scan = m.scanned
      ? `<div class="range"><span style="left:${(100 * (m.scanned[0] - lo)) / (hi - lo)}%;width:${(100 * (m.scanned[1] - m.scanned[0])) / (hi - lo)}%"></span></div>`
      : "";
    div.innerHTML =
      `<label><span>${optional ? `<input type="checkbox" id="use_${k}"${k === "yuki" ? " checked" : ""}> ` : ""}${LABELS[k]}</span>` +
      `<input type="number" id="num_${k}" min="${lo}" max="${hi}" step="0.1" value="${value}"> cm</label>` +
      `<input type="range" id="${k}" name="${k}" min="${lo}" max="${hi}" step="0.1" value="${value}" aria-label="${k}">` +
      scan +
      `<div class="lim"><span>${lo.toFixed(1)}</span><span>${m.scanned ? `scanned ${m.scanned[0]}–${m.scanned[1]}` : "sizing range"}</span><span>${hi.toFixed(1)}</span></div>`;
    form.appendChild(div);
    const range = div.querySelector(`#${k}`), num = div.querySelector(`#num_${k}`);
    range.addEventListener("input", () => { num.value = range.value; request(); });
    num.addEventListener("change", () => {
      const x = Math.min(hi, Math.max(lo, Number(num.value)));
      num.value = range.value = x;
      request();
    });
    const use = div.querySelector(`#use_${k}`);
    if (use) use.addEventListener("change", request);
  }
}

function body() {
  const b = {};
  for (const [k, m] of Object.entries(limits.measurements)) {
    const use = document.getElementById(`use_${k}`);
    if (m.required || (use && use.checked)) b[k] = Number(document.getElementById(k).value);
  }
  return b;
}

function request() {
  queued = { body: body(), t0: performance.now() };
  if (!inflight) send();
}

async function send() {
  const job = queued;
  queued = null;
  inflight = true;
  try {
    const r = await fetch("/api/tryon", { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(job.body) });
    if (!r.ok) {
      const e = await r.json();
      say(`${e.field ? e.field + ": " : ""}${e.error}`, true);
    } else {
      const buf = await r.arrayBuffer();
      const tFetched = performance.now();
      const server = Number(r.headers.get("X-Server-Ms")), glbMs = Number(r.headers.get("X-Glb-Ms"));
      const gltf = await loader.parseAsync(buf, "");
      const tParsed = performance.now();
      show(gltf);
      await afterPaint(v.render);
      const ms = performance.now() - job.t0;
      state.phases = { fetch: tFetched - job.t0, parse: tParsed - tFetched, draw: performance.now() - tParsed, render: v.stats.lastMs, software: v.stats.software };
      state.body = job.body;
      state.updates += 1;
      state.lastLatencyMs = ms;
      state.latencies.push(ms);
      const x = gltf.asset.extras;
      const flagged = x.extrapolated_measurements || []; // the glb omits an empty list
      say(`${r.headers.get("X-Cached") === "1" ? "cached" : `fit ${x.ms.fit.toFixed(0)} ms, texture ${x.ms.texture.toFixed(0)} ms, glb ${glbMs.toFixed(0)} ms`}; server ${server.toFixed(0)} ms; on screen in ${ms.toFixed(0)} ms` +
        (flagged.length ? ` — extrapolated: ${flagged.map((e) => e.measurement).join(", ")}` : ""));
    }
  } catch (err) {
    state.errors.push(String(err));
    say(String(err), true);
  } finally {
    inflight = false;
    if (queued) send();
  }
}

function show(gltf) {
  let found = null;
  gltf.scene.traverse((o) => { if (o.isMesh && !found) found = o; });
  const material = mesh ? mesh.material : (v.stats.software ? new THREE.MeshLambertMaterial({ side: THREE.DoubleSide }) : new THREE.MeshStandardMaterial({ side: THREE.DoubleSide, roughness: 0.9, metalness: 0 }));
  if (mesh) { v.scene.remove(mesh); mesh.geometry.dispose(); }
  found.material.dispose();
  mesh = new THREE.Mesh(found.geometry, material);
  v.scene.add(mesh);
  applyMaterial(false); // the caller draws
  mesh.geometry.computeBoundingBox();
  const bb = mesh.geometry.boundingBox;
  state.bbox = { min: bb.min.toArray(), max: bb.max.toArray() };
  const x = gltf.asset.extras;
  state.table = x.dimensions;
  const rows = Object.entries(x.dimensions).map(([d, e]) =>
    `<tr><td>${d}</td><td>${e.target_cm.toFixed(2)}</td><td>${e.achieved_cm.toFixed(2)}</td><td>${(100 * e.rel_error).toFixed(3)} %</td></tr>`);
  document.querySelector("#table tbody").innerHTML = rows.join("");
}

async function main() {
  limits = await (await fetch("/api/limits")).json();
  for (const p of limits.patterns) patternSel.add(new Option(p, p, false, p === limits.default_pattern));
  patternSel.addEventListener("change", () => applyMaterial());
  corrected.addEventListener("change", () => applyMaterial());
  document.getElementById("front").addEventListener("click", () => v.view("front"));
  document.getElementById("back").addEventListener("click", () => v.view("back"));
  buildForm();
  request();
}
main().catch((e) => { state.errors.push(String(e)); say(String(e), true); });
