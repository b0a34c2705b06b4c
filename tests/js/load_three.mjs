// Load .glb files with three.js' GLTFLoader, as a browser page would; print what it sees.
// Usage: node load_three.mjs FILE...   (one JSON line per file; exit 1 on a load error)
import { readFile } from "node:fs/promises";
import { GLTFLoader } from "three/examples/jsm/loaders/GLTFLoader.js";

let failed = false;
for (const path of process.argv.slice(2)) {
  const buf = await readFile(path);
  const data = buf.buffer.slice(buf.byteOffset, buf.byteOffset + buf.byteLength);
  try {
    const gltf = await new Promise((resolve, reject) => new GLTFLoader().parse(data, "", resolve, reject));
    const meshes = [];
    gltf.scene.traverse((o) => {
      if (!o.isMesh) return;
      const g = o.geometry;
      g.computeBoundingBox();
      meshes.push({
        name: o.name,
        vertices: g.attributes.position.count,
        triangles: g.index.count / 3,
        uv: g.attributes.uv !== undefined,
        morphTargets: o.morphTargetDictionary ?? {},
        morphPositions: (g.morphAttributes.position ?? []).length,
        bboxMin: g.boundingBox.min.toArray(),
        bboxMax: g.boundingBox.max.toArray(),
      });
    });
    console.log(JSON.stringify({ file: path, meshes }));
  } catch (e) {
    console.log(JSON.stringify({ file: path, error: String(e) }));
    failed = true;
  }
}
process.exit(failed ? 1 : 0);
