import pytest

from kimono_pipeline.config import ManifestError, load_config, load_manifest
from tests.conftest import ROOT

GOOD = (ROOT / "raw_scans" / "manifest.tsv").read_text()


def _write(tmp_path, text):
    p = tmp_path / "manifest.tsv"
    p.write_text(text)
    return p


def _with_cell(line_no, col, value):
    """The shipped manifest with one cell replaced (line_no 0 is the header)."""
    lines = GOOD.splitlines()
    cells = lines[line_no].split("\t")
    cells[col] = value
    lines[line_no] = "\t".join(cells)
    return "\n".join(lines) + "\n"


def test_shipped_manifest_and_config_validate():
    rows = load_manifest(ROOT / "raw_scans" / "manifest.tsv")
    assert len(rows) == 15
    assert [r["role"] for r in rows].count("base") == 1
    assert load_config(ROOT / "config.yaml")["base_scan"] == rows[0]["id"]


def test_bad_number_names_row_and_field(tmp_path):
    with pytest.raises(ManifestError, match=r"row 4 .*field 'bust': expected a number"):
        load_manifest(_write(tmp_path, _with_cell(3, 3, "ninety")))


def test_out_of_range_and_bad_role_name_the_field(tmp_path):
    with pytest.raises(ManifestError, match=r"row 3 .*field 'height'"):
        load_manifest(_write(tmp_path, _with_cell(2, 2, "300")))
    with pytest.raises(ManifestError, match=r"row 3 .*field 'role'"):
        load_manifest(_write(tmp_path, _with_cell(2, 1, "maybe")))


def test_duplicate_ids_and_missing_base(tmp_path):
    lines = GOOD.splitlines()
    with pytest.raises(ManifestError, match="duplicate id"):
        load_manifest(_write(tmp_path, "\n".join(lines + [lines[2]]) + "\n"))
    no_base = [lines[0]] + lines[2:]
    with pytest.raises(ManifestError, match="exactly one 'base' row"):
        load_manifest(_write(tmp_path, "\n".join(no_base) + "\n"))


def test_bad_config_names_the_key(tmp_path):
    p = tmp_path / "config.yaml"
    p.write_text((ROOT / "config.yaml").read_text().replace("bolt_width: 37.88", "bolt_width: 3"))
    with pytest.raises(ManifestError, match=r"key 'sizing.bolt_width'"):
        load_config(p)
