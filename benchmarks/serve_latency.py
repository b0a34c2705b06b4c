"""Try-on latency: a changed measurement -> the new kimono drawn, in headless chromium.

Run after the main job: .venv/bin/python benchmarks/serve_latency.py [--repeats 30]

Starts ``kimono-pipeline serve`` on results/library/library.npz (loopback, a free
port) and drives the try-on page with tests/js/tryon.mjs: each height change goes
through sizing, fit, texture correction, glb encoding, transfer, three.js parsing
and one drawn frame (WebGL on the CPU: SwiftShader). Also times the server alone
(POST /api/tryon, distinct bodies so no cache hit). Goal (issue 8): <= 150 ms.
"""

import argparse
import json
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--library", default=str(ROOT / "results/library/library.npz"))
    a = ap.parse_args()
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    cmd = [
        sys.executable,
        "-m",
        "kimono_pipeline.cli",
        "--quiet",
        "serve",
        "--library",
        a.library,
        "--port",
        str(port),
    ]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    url = f"http://127.0.0.1:{port}/"
    try:
        for _ in range(600):
            try:
                urllib.request.urlopen(url + "api/limits", timeout=2)
                break
            except OSError:
                time.sleep(0.2)
        server = []
        for i in range(a.repeats):
            body = {"height": 150.0 + 0.5 * i, "bust": 84.0, "waist": 65.0, "hip": 92.0, "yuki": 65.0}
            req = urllib.request.Request(
                url + "api/tryon",
                data=json.dumps(body).encode(),
                headers={"Content-Type": "application/json"},
            )
            t0 = time.perf_counter()
            with urllib.request.urlopen(req) as r:
                size = len(r.read())
            server.append(1000 * (time.perf_counter() - t0))
        with tempfile.TemporaryDirectory() as tmp:
            r = subprocess.run(
                ["node", "tryon.mjs", url, tmp, str(a.repeats)], cwd=ROOT / "tests/js",
                capture_output=True, text=True, check=True,
            )  # fmt: skip
        seen = json.loads(r.stdout)
    finally:
        proc.terminate()
        proc.wait()
    lat = np.array(seen["latency_ms"])
    for k in ("fetch", "parse", "draw", "render"):
        print(f"tryon_{k}_ms_median: {np.median([p[k] for p in seen['phases']]):.1f}")
    print(f"glb_bytes: {size}")
    print(f"server_ms_median: {np.median(server):.1f}")
    print(f"tryon_latency_ms_median: {np.median(lat):.1f}")
    print(f"tryon_latency_ms_p90: {np.percentile(lat, 90):.1f}")
    print(f"tryon_latency_ms_max: {lat.max():.1f}")


if __name__ == "__main__":
    main()
