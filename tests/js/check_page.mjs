// Load a page in Debian's headless chromium (playwright-core, no downloaded browser),
// save a full-page screenshot and print what a reader would see as JSON:
// the title, the section headings, the images and whether each decoded, the
// console errors. Exit 1 on a console error or a broken image.
// usage: node check_page.mjs URL SCREENSHOT.png
import { chromium } from "playwright-core";
import { LAUNCH } from "./browser.mjs";


async function main() {
  const [url, shot] = process.argv.slice(2);
  const browser = await chromium.launch(LAUNCH);
  try {
    const page = await browser.newPage({ viewport: { width: 1280, height: 900 } });
    const errors = [];
    page.on("console", (m) => { if (m.type() === "error") errors.push(m.text()); });
    page.on("pageerror", (e) => errors.push(String(e)));
    await page.goto(url, { waitUntil: "load" });
    const info = await page.evaluate(() => ({
      title: document.title,
      headings: [...document.querySelectorAll("h2")].map((h) => h.textContent),
      images: [...document.images].map((i) => ({ alt: i.alt, w: i.naturalWidth, h: i.naturalHeight, ok: i.complete && i.naturalWidth > 0 })),
      height: document.documentElement.scrollHeight,
    }));
    await page.screenshot({ path: shot, fullPage: true });
    const broken = info.images.filter((i) => !i.ok).length;
    console.log(JSON.stringify({ ...info, broken, errors }));
    process.exitCode = errors.length || broken ? 1 : 0;
  } finally {
    await browser.close();
  }
}

main().catch((e) => { console.error(String(e)); process.exitCode = 2; });
