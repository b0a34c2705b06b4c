"""The virtual tailor against the tailoring dimensions it was built from."""

import numpy as np
import pytest

from kimono_pipeline.mesh.measure import (
    kimono_dimensions,
    manifold_report,
    self_intersections,
    stretch_report,
)
from kimono_pipeline.tailoring.bolt import PART_ID
from kimono_pipeline.tailoring.constants import DIMENSION_RTOL, STRETCH_AREA_FRACTION, STRETCH_RANGE

#: Dimensions the worn surface shows. Not shown: 合褄幅 and 褄下 (the 衿先 is
#: folded inside the おはしょり), 衽下がり (under the collar).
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
    "kurikoshi",
    "erihaba",
    "mitake",
    "ohashori",
]


@pytest.mark.parametrize("i", range(7))
def test_dimensions_equal_the_tailoring_within_half_a_percent(seven_kimono, i):
    k = seven_kimono[i]
    m = kimono_dimensions(k.V, k.F, k.uv, k.face_part, k.edge_sets, k.info["uv_probes"])
    for name in SHOWN:
        assert m[name] == pytest.approx(k.dims[name], rel=DIMENSION_RTOL), name


@pytest.mark.parametrize("i", range(7))
def test_surface_is_a_manifold_with_boundary_without_self_intersection(seven_kimono, i):
    k = seven_kimono[i]
    r = manifold_report(k.F, len(k.V))
    assert r["non_manifold_edges"] == 0
    assert r["misoriented_edges"] == 0
    assert r["vertices_with_many_boundary_edges"] == 0  # no bowtie vertex
    assert r["unused_vertices"] == 0
    assert self_intersections(k.V, k.F) == 0


@pytest.mark.parametrize("i", range(7))
def test_cloth_barely_stretches_and_no_uv_flips(seven_kimono, i):
    r = stretch_report(seven_kimono[i].V, seven_kimono[i].F, seven_kimono[i].uv, *STRETCH_RANGE)
    assert r["area_fraction_in_range"] >= STRETCH_AREA_FRACTION
    assert r["flipped"] == 0


@pytest.mark.parametrize("i", range(7))
def test_the_dress_form_never_cuts_into_the_garment(seven_kimono, i):
    """The scanner's mannequin (neck stub, hands, stand) stays outside the cloth:
    with the neck at the side seams' depth, the back of the collar lay 0.9-2.9 cm
    inside it on all seven (2.9 and 2.6 cm on the 166 and 168 cm bodies, whose
    collars are pulled back least)."""
    import trimesh

    from kimono_pipeline.synthetic.mannequin import NECK_GAP, build_mannequin
    from tests.conftest import SEVEN_BODIES

    k = seven_kimono[i]
    # vertices and edge midpoints: a thin part could pass between vertices
    E = np.concatenate([k.F[:, [0, 1]], k.F[:, [1, 2]], k.F[:, [2, 0]]])
    P = np.concatenate([k.V, 0.5 * (k.V[E[:, 0]] + k.V[E[:, 1]])])
    for j, (mesh, _) in enumerate(build_mannequin(SEVEN_BODIES[i], k.info, k.V)):
        near = np.all((P > mesh.bounds[0] - 1.0) & (P < mesh.bounds[1] + 1.0), axis=1)
        if not near.any():
            continue
        depth = trimesh.proximity.signed_distance(mesh, P[near]).max()  # trimesh: > 0 inside
        assert depth <= (-0.9 * NECK_GAP if j == 0 else 0.0), (j, depth)


def test_all_bodies_share_the_template_topology(seven_kimono):
    F0 = seven_kimono[3].F
    for k in seven_kimono:
        assert np.array_equal(k.F, F0)
        assert k.V.shape == seven_kimono[3].V.shape
    # a taller body's kimono reaches higher in the template frame
    assert seven_kimono[-1].V[:, 1].max() > seven_kimono[0].V[:, 1].max() + 10
    assert 10_000 <= len(seven_kimono[3].V) <= 20_000


def test_uv_lies_in_each_part_s_bolt_piece(seven_kimono):
    k = seven_kimono[3]
    for name, r in k.layout.rects.items():
        m = k.face_part == PART_ID[name]
        if m.any():
            assert r.contains(k.uv[m]).all(), name


def test_ohashori_uv_jump_is_the_length_the_fold_takes_up(seven_kimono):
    for k in seven_kimono:
        m = kimono_dimensions(k.V, k.F, k.uv, k.face_part, k.edge_sets, k.info["uv_probes"])
        assert m["ohashori"] == pytest.approx(k.dims["mitake"] - k.dims["kitake"], abs=1e-6)


def test_generator_is_deterministic(template_spec, seven_kimono):
    from kimono_pipeline.synthetic.synth import kimono_for
    from tests.conftest import SEVEN_BODIES

    again = kimono_for(SEVEN_BODIES[3], template_spec)
    assert again.V.tobytes() == seven_kimono[3].V.tobytes()
    assert again.uv.tobytes() == seven_kimono[3].uv.tobytes()
