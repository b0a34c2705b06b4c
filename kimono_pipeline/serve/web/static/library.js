// Library page: library.glb with one slider per named morph target (mesh.extras.targetNames).
import { GLTFLoader } from "three/addons/loaders/GLTFLoader.js";
import { makeViewer } from "./viewer.js";

const state = (window.library = { targets: [], errors: [], bbox: null });
const v = makeViewer(document.getElementById("view"));
const { THREE } = v;
const status = document.getElementById("status");
let mesh;

function bbox() {
  // the morphed positions: base + sum of weight * offset, as the GPU draws them
  const pos = mesh.geometry.attributes.position, morphs = mesh.geometry.morphAttributes.position;
  const box = new THREE.Box3(), p = new THREE.Vector3(), d = new THREE.Vector3();
  for (let i = 0; i < pos.count; i++) {
    p.fromBufferAttribute(pos, i);
    mesh.morphTargetInfluences.forEach((w, t) => { if (w) p.addScaledVector(d.fromBufferAttribute(morphs[t], i), w); });
    box.expandByPoint(p);
  }
  state.bbox = { min: box.min.toArray(), max: box.max.toArray() };
}

async function main() {
  const gltf = await new GLTFLoader().loadAsync("/api/library.glb");
  gltf.scene.traverse((o) => { if (o.isMesh && !mesh) mesh = o; });
  mesh.material = new THREE.MeshStandardMaterial({ color: 0x6d7fa6, side: THREE.DoubleSide, roughness: 0.85 });
  v.scene.add(gltf.scene);
  const form = document.getElementById("targets");
  for (const [name, index] of Object.entries(mesh.morphTargetDictionary)) {
    state.targets.push(name);
    const div = document.createElement("div");
    div.className = "m";
    div.innerHTML = `<label><span>${name}</span><output id="out_${index}">0.00</output></label>` +
      `<input type="range" id="t_${index}" min="0" max="1" step="0.01" value="0" aria-label="${name}">`;
    form.appendChild(div);
    const r = div.querySelector("input"), out = div.querySelector("output");
    r.addEventListener("input", () => {
      mesh.morphTargetInfluences[index] = Number(r.value);
      out.value = Number(r.value).toFixed(2);
      bbox();
      v.render();
    });
  }
  document.getElementById("reset").addEventListener("click", () => {
    form.querySelectorAll("input").forEach((r) => { r.value = 0; r.dispatchEvent(new Event("input")); });
  });
  bbox();
  status.textContent = `${state.targets.length} morph targets`;
  v.render();
}
main().catch((e) => { state.errors.push(String(e)); status.textContent = String(e); });
