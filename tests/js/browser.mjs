// Launch options for Debian's chromium under playwright-core (no downloaded browser).
export const LAUNCH = {
  executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
  headless: true,
  // the machine's network is closed: no background connections; no sandbox as root;
  // WebGL on the CPU (SwiftShader), there is no GPU
  args: [
    "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--enable-unsafe-swiftshader",
  ],
};
