// The three.js scene both pages share: renderer, camera, orbit, light, front/back views.
// Units: the glb is in metres, +Y up, +Z the wearer's front.
import * as THREE from "three";
import { OrbitControls } from "three/addons/controls/OrbitControls.js";

export function makeViewer(container) {
  // CPU-only WebGL (SwiftShader, as on a machine without GPU): no MSAA, which costs it
  // most of a frame; a GPU draws with it
  const probe = document.createElement("canvas").getContext("webgl2");
  const info = probe && probe.getExtension("WEBGL_debug_renderer_info");
  const software = !!info && /SwiftShader|llvmpipe|software/i.test(probe.getParameter(info.UNMASKED_RENDERER_WEBGL));
  const renderer = new THREE.WebGLRenderer({ antialias: !software, preserveDrawingBuffer: true });
  renderer.setPixelRatio(window.devicePixelRatio);
  renderer.outputColorSpace = THREE.SRGBColorSpace;
  container.appendChild(renderer.domElement);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0xf2f0ee);
  const camera = new THREE.PerspectiveCamera(30, 1, 0.05, 50);
  const controls = new OrbitControls(camera, renderer.domElement);
  scene.add(new THREE.HemisphereLight(0xffffff, 0x8d8580, 1.6));
  const sun = new THREE.DirectionalLight(0xffffff, 1.8);
  sun.position.set(-1.5, 2.5, 3);
  scene.add(sun);
  const back = new THREE.DirectionalLight(0xffffff, 0.6);
  back.position.set(1, 1.5, -3);
  scene.add(back);

  function resize() {
    const w = container.clientWidth, h = container.clientHeight;
    renderer.setSize(w, h, false);
    renderer.domElement.style.width = "100%";
    renderer.domElement.style.height = "100%";
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
  }
  window.addEventListener("resize", () => { resize(); render(); });
  resize();

  const stats = { frames: 0, lastMs: 0, software };
  function render() {
    const t0 = performance.now();
    renderer.render(scene, camera);
    stats.frames += 1;
    stats.lastMs = performance.now() - t0;
  }
  controls.addEventListener("change", render);

  // front (+Z) or back (-Z), framing a kimono 1.4 m tall
  function view(side) {
    const z = side === "back" ? -4.2 : 4.2;
    controls.target.set(0, 0.72, 0);
    camera.position.set(0, 0.85, z);
    controls.update();
    render();
  }
  view("front");
  return { THREE, renderer, scene, camera, controls, render, view, stats };
}

// draws the next frame and resolves once it has been handed to the screen
export function afterPaint(render) {
  return new Promise((resolve) => requestAnimationFrame(() => { render(); requestAnimationFrame(() => resolve()); }));
}
