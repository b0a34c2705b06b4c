// Drive the try-on page of a running `kimono-pipeline serve` in Debian's headless chromium:
// wait for the first kimono, move the height slider to the top of the scanned range, wait for
// the new mesh, then
// time `repeats` further slider changes (changed measurement -> new mesh drawn), switch the
// bolt, toggle the UVs, turn to the back, save screenshots, and open the library page and
// move one morph slider. Prints one JSON object; exit 1 on a console error.
// usage: node tryon.mjs URL OUT_DIR [repeats]
import { chromium } from "playwright-core";
import { LAUNCH } from "./browser.mjs";

const [url, out, repeatsArg] = process.argv.slice(2);
const repeats = Number(repeatsArg ?? 10);
const height = (b) => b.max[1] - b.min[1];
const errors = [];

async function main() {
  const browser = await chromium.launch(LAUNCH);
  try {
    const page = await browser.newPage({ viewport: { width: 1280, height: 820 } });
    page.on("console", (m) => { if (m.type() === "error") errors.push(m.text()); });
    page.on("pageerror", (e) => errors.push(String(e)));
    await page.goto(url, { waitUntil: "load" });
    const updated = (n) => page.waitForFunction((k) => window.tryon.updates >= k, n, { timeout: 60000 });
    await updated(1);
    const first = await page.evaluate(() => window.tryon.bbox);
    const slider = page.locator("#height");
    // the top of the scanned heights (beyond it a tall body may need more than one bolt)
    const limits = await page.evaluate(async () => (await fetch("/api/limits")).json());
    const [low, top] = limits.measurements.height.scanned;
    await slider.fill(String(top));
    await updated(2);
    const tall = await page.evaluate(() => window.tryon.bbox);
    const table = await page.evaluate(() => window.tryon.table);
    const tallBody = await page.evaluate(() => window.tryon.body);
    await page.screenshot({ path: `${out}/tryon_tall.png` });
    // latency: a new height each time (never one the server has cached), one change at a time
    const lat = [], phases = [];
    for (let i = 0; i < repeats; i++) {
      const value = (low + 1 + ((0.3 * i) % (top - low - 2))).toFixed(1);
      const n = await page.evaluate(() => window.tryon.updates);
      await slider.fill(value);
      await updated(n + 1);
      lat.push(await page.evaluate(() => window.tryon.lastLatencyMs));
      phases.push(await page.evaluate(() => window.tryon.phases));
    }
    await page.selectOption("#pattern", "check");
    await page.uncheck("#corrected");
    await page.screenshot({ path: `${out}/tryon_check_uncorrected.png` });
    await page.check("#corrected");
    await page.click("#back");
    await page.screenshot({ path: `${out}/tryon_check_back.png` });
    await page.click("#front");
    await page.selectOption("#pattern", "asanoha");
    await page.screenshot({ path: `${out}/tryon.png` });
    const status = await page.textContent("#status");
    // the library page: one slider per morph target; moving one changes the mesh
    const lib = await browser.newPage({ viewport: { width: 1280, height: 820 } });
    lib.on("console", (m) => { if (m.type() === "error") errors.push(m.text()); });
    lib.on("pageerror", (e) => errors.push(String(e)));
    await lib.goto(new URL("/library", url).href, { waitUntil: "load" });
    await lib.waitForFunction(() => window.library.bbox !== null, null, { timeout: 60000 });
    const targets = await lib.evaluate(() => window.library.targets);
    const rest = await lib.evaluate(() => window.library.bbox);
    await lib.locator("#t_0").fill("1");
    const morphed = await lib.evaluate(() => window.library.bbox);
    await lib.screenshot({ path: `${out}/library.png` });
    lat.sort((a, b) => a - b);
    console.log(JSON.stringify({
      first_height_m: height(first), tall_height_m: height(tall), slider: [low, top], table, tall_body: tallBody, status,
      latency_ms: lat, phases, latency_ms_median: lat[Math.floor(lat.length / 2)],
      library_targets: targets, library_rest_bbox: rest, library_morphed_bbox: morphed, errors,
    }));
    process.exitCode = errors.length ? 1 : 0;
  } finally {
    await browser.close();
  }
}
main().catch((e) => { console.error(String(e), JSON.stringify(errors)); process.exitCode = 2; });
