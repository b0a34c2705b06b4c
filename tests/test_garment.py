"""The virtual tailor against the tailoring dimensions it was built from."""

import numpy as np
import pytest

from kimono_pipeline.bolt import PART_ID
from kimono_pipeline.constants import DIMENSION_RTOL, STRETCH_AREA_FRACTION
from kimono_pipeline.measure import (
    dimensions,
    manifold_report,
    self_intersections,
    stretch_report,
    uv_dimensions,
)

#: Dimensions the worn surface shows, measured along their edge sets.
SHOWN = [
    "kitake",
    "yuki",
    "katahaba",
    "sodehaba",
    "sodetake",
    "sodetsuke",
    "sodeguchi",
    "miyatsuguchi",
    "maehaba",
    "ushirohaba",
    "okumihaba",
    "dakihaba",
    "erikata_aki",
    "erihaba",
    "mitake",
    "ohashori",
]
#: Shown too, but not yet reached (see the closing note of the foundation issue).
NOT_YET = ["kurikoshi"]


def _measure(k):
    m = dimensions(k.V, k.edge_sets)
    m.update(
        uv_dimensions(k.uv, k.F, k.face_part, k.info["uv_probes"], PART_ID["migoro_L"], m["erihaba"] / 2)
    )
    return m


@pytest.mark.parametrize("i", range(7))
def test_dimensions_equal_the_tailoring_within_half_a_percent(seven_kimono, i):
    k = seven_kimono[i]
    m = _measure(k)
    for name in SHOWN:
        assert m[name] == pytest.approx(k.dims[name], rel=DIMENSION_RTOL), name


@pytest.mark.xfail(strict=True, reason="kurikoshi column near the fold is stretched (open)")
def test_kurikoshi_within_half_a_percent(seven_kimono):
    for k in seven_kimono:
        assert _measure(k)["kurikoshi"] == pytest.approx(k.dims["kurikoshi"], rel=DIMENSION_RTOL)


@pytest.mark.parametrize("i", range(7))
def test_surface_is_an_oriented_edge_manifold_without_self_intersection(seven_kimono, i):
    k = seven_kimono[i]
    r = manifold_report(k.F, len(k.V))
    assert r["non_manifold_edges"] == 0
    assert r["misoriented_edges"] == 0
    assert r["unused_vertices"] == 0
    assert self_intersections(k.V, k.F) == 0


@pytest.mark.xfail(
    strict=True, reason="6 bowtie vertices at the armhole top and bottom, where the furi meets the 身八つ口"
)
def test_every_vertex_is_manifold(seven_kimono):
    for k in seven_kimono:
        assert manifold_report(k.F, len(k.V))["vertices_with_many_boundary_edges"] == 0


@pytest.mark.xfail(
    strict=True,
    reason="shoulder-flap shear: 82-85% of the area in range; 17 flipped collar faces at the neck",
)
def test_cloth_barely_stretches(seven_kimono):
    for k in seven_kimono:
        r = stretch_report(k.V, k.F, k.uv)
        assert r["area_fraction_in_range"] >= STRETCH_AREA_FRACTION
        assert r["flipped"] == 0


def test_all_bodies_share_the_template_topology(seven_kimono):
    F0 = seven_kimono[3].F
    for k in seven_kimono:
        assert np.array_equal(k.F, F0)
        assert k.V.shape == seven_kimono[3].V.shape
    # a taller body's kimono reaches higher in the template frame
    assert seven_kimono[-1].V[:, 1].max() > seven_kimono[0].V[:, 1].max() + 10


def test_uv_lies_in_each_part_s_bolt_piece_away_from_the_collar(seven_kimono):
    k = seven_kimono[3]
    for name, r in k.layout.rects.items():
        if name in ("eri", "tomoeri"):
            continue
        m = k.face_part == PART_ID[name]
        if m.any():
            assert r.contains(k.uv[m]).all(), name


def test_generator_is_deterministic(template_spec, seven_kimono):
    from kimono_pipeline.synth import kimono_for
    from tests.conftest import SEVEN_BODIES

    again = kimono_for(SEVEN_BODIES[3], template_spec)
    assert again.V.tobytes() == seven_kimono[3].V.tobytes()
    assert again.uv.tobytes() == seven_kimono[3].uv.tobytes()
