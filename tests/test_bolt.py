import numpy as np
import pytest

from kimono_pipeline.tailoring.bolt import LayoutError, cutting_layout
from kimono_pipeline.tailoring.sizing import tailoring_dimensions


@pytest.fixture
def dims():
    return tailoring_dimensions(height=158, bust=83, waist=64, hip=91, yuki=65)


def test_layout_has_eight_parts_inside_the_bolt_without_overlap(dims):
    lay = cutting_layout(dims)
    assert len(lay.rects) == 8
    boxes = []
    for r in lay.rects.values():
        assert 0 <= r.u0 and r.u0 + r.width <= lay.bolt_width + 1e-9
        assert 0 <= r.v0 and r.v0 + r.length <= lay.used_length + 1e-9
        boxes.append((r.u0, r.v0, r.u0 + r.width, r.v0 + r.length))
    for i, a in enumerate(boxes):
        for b in boxes[i + 1 :]:
            overlap = min(a[2], b[2]) - max(a[0], b[0]) > 1e-9 and min(a[3], b[3]) - max(a[1], b[1]) > 1e-9
            assert not overlap
    # docs/tailoring.md 3.2: a standard body uses about 11.7-12.7 m of bolt
    assert 1100 < lay.used_length < 1300


def test_body_panel_is_twice_fold_to_hem(dims):
    lay = cutting_layout(dims)
    assert lay.rects["migoro_L"].length == pytest.approx(2 * (158 + dims["kurikoshi"] + 2.0))


def test_short_or_narrow_bolt_is_a_clear_error(dims):
    with pytest.raises(LayoutError, match="bolt_length is 900"):
        cutting_layout(dims, bolt_length=900)
    with pytest.raises(LayoutError, match="half-width strip"):
        cutting_layout(dims, bolt_width=30.0)
    np.testing.assert_allclose(cutting_layout(dims).to_bolt("sode_L", [[0, 0]]), [[0, 0]])
