"""Report the virtual tailor's figures: dimensions, stretch, manifoldness, timing.

Run: .venv/bin/python benchmarks/generator_report.py
"""

import time

import numpy as np

from kimono_pipeline.mesh.measure import (
    kimono_dimensions,
    manifold_report,
    self_intersections,
    stretch_report,
)
from kimono_pipeline.synthetic.synth import BASE, TARGETS, kimono_for, template_spec

t0 = time.perf_counter()
spec = template_spec()
print(f"template spec: {time.perf_counter() - t0:.2f} s")
for body in [BASE, *TARGETS]:
    t0 = time.perf_counter()
    k = kimono_for(body, spec)
    dt = time.perf_counter() - t0
    m = kimono_dimensions(k.V, k.F, k.uv, k.face_part, k.edge_sets, k.info["uv_probes"])
    err = {n: 100 * (v / k.dims[n] - 1) for n, v in m.items()}
    worst = max((abs(e), n) for n, e in err.items())
    st = stretch_report(k.V, k.F, k.uv)
    mr = manifold_report(k.F, len(k.V))
    print(
        f"{body['id']:12s} V={len(k.V)} build={dt:.2f}s worst_dim={worst[1]} {worst[0]:.3f}% "
        f"stretch_in_[0.9,1.1]={st['area_fraction_in_range']:.3f} "
        f"flipped={st['flipped']} nm_edges={mr['non_manifold_edges']} "
        f"bowtie_vertices={mr['vertices_with_many_boundary_edges']} self_int={self_intersections(k.V, k.F)}"
    )
print("median |dim error| (%):", np.round(np.median([abs(e) for e in err.values()]), 3))
