// Validate .glb files with the Khronos glTF validator; print one JSON line per file.
// Usage: node validate_gltf.mjs FILE...   (exit 1 when any file has errors)
import { readFile } from "node:fs/promises";
import validator from "gltf-validator";

let failed = false;
for (const path of process.argv.slice(2)) {
  const data = new Uint8Array(await readFile(path));
  const report = await validator.validateBytes(data, { uri: path, maxIssues: 100 });
  const issues = report.issues;
  const messages = issues.messages.filter((m) => m.severity <= 1).map((m) => `${m.code} ${m.pointer ?? ""} ${m.message}`);
  console.log(JSON.stringify({ file: path, errors: issues.numErrors, warnings: issues.numWarnings, infos: issues.numInfos, messages }));
  failed ||= issues.numErrors > 0;
}
process.exit(failed ? 1 : 0);
