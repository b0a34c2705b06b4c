import json

import pytest

from kimono_pipeline.tailoring.constants import BU, SUN
from kimono_pipeline.tailoring.sizing import DIMENSION_NAMES, SizingError, tailoring_dimensions

STD = dict(height=158, bust=83, waist=64, hip=91, yuki=65)


def test_standard_body_follows_the_default_formulas():
    d = tailoring_dimensions(**STD)
    # docs/tailoring.md 2.6, evaluated by hand for the 9AR body
    assert d["mitake"] == pytest.approx(158.0)
    assert d["kitake"] == pytest.approx(0.83 * 158)
    assert d["ohashori"] == pytest.approx(158 - 0.83 * 158)
    assert d["ushirohaba"] == pytest.approx(91 / 4 + 6)
    assert d["maehaba"] == pytest.approx(91 / 4 + 1)
    assert d["sodehaba"] == pytest.approx(65 / 2 + 2.5 * BU)
    assert d["katahaba"] + d["sodehaba"] == pytest.approx(65.0)
    assert d["okumihaba"] == pytest.approx(4 * SUN)
    assert d["aizumahaba"] == pytest.approx(4 * SUN - 3 * BU)
    assert d["dakihaba"] == pytest.approx(83 / 4 + 2)
    assert d["tsumashita"] == pytest.approx(79.0)
    assert d["sodetake"] == pytest.approx(13 * SUN)


def test_standard_body_lies_in_the_published_ranges():
    # docs/tailoring.md 1, "Range across sources" (cm)
    ranges = {
        "kitake": (126, 138),
        "yuki": (62, 70),
        "katahaba": (30, 35),
        "sodehaba": (32, 35),
        "maehaba": (22.7, 24.6),
        "ushirohaba": (28.4, 30.3),
        "ohashori": (23, 30),
        "tsumashita": (76, 83),
        "erikata_aki": (8.5, 10),
    }
    d = tailoring_dimensions(**STD)
    for k, (lo, hi) in ranges.items():
        assert lo <= d[k] <= hi, k


def test_alternative_formulas_are_selectable():
    d = tailoring_dimensions(**STD, formulas={"kitake": "height_minus_26", "sodetake": "ratio_03"})
    assert d["kitake"] == pytest.approx(132.0)
    assert d["sodetake"] == pytest.approx(0.3 * 158)
    with pytest.raises(SizingError, match="formula for 'kitake'"):
        tailoring_dimensions(**STD, formulas={"kitake": "nonsense"})


def test_limits_name_the_value_and_the_limit():
    with pytest.raises(SizingError, match=r"height=120 cm is outside the realistic adult range"):
        tailoring_dimensions(height=120, bust=83, waist=64, hip=91)
    with pytest.raises(SizingError, match=r"hip=104 cm .* hip limit"):
        tailoring_dimensions(height=158, bust=90, waist=70, hip=104)
    with pytest.raises(SizingError, match=r"yuki=75.0 cm .* bolt limit"):
        tailoring_dimensions(**{**STD, "yuki": 75})


def test_wide_bolt_serves_a_wide_hip_and_is_flagged():
    d = tailoring_dimensions(height=158, bust=90, waist=70, hip=104, bolt_width=40.0)
    assert d["wide_bolt"] is True
    assert d["wrap_ease"] == pytest.approx(3.0)
    assert 2 * d["ushirohaba"] + d["maehaba"] + d["okumihaba"] == pytest.approx(107.0)


def _sizing_cli(cli, *args):
    """``kimono-pipeline sizing`` of the 9AR body (in this process): (exit status, stdout, stderr)."""
    return cli(["sizing", "--height", "158", "--bust", "83", "--waist", "64", *args])


def test_cli_prints_every_dimension_as_json(cli):
    code, out, err = _sizing_cli(cli, "--hip", "91", "--yuki", "65", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert set(DIMENSION_NAMES) <= set(d)
    assert d["kitake"] == pytest.approx(131.14)


def test_cli_bad_body_exits_non_zero_with_a_message(cli):
    code, _, err = _sizing_cli(cli, "--hip", "140")
    assert code == 2
    assert "hip=140" in err
