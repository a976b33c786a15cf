"""The ``swgjax compare`` command: table, summary, JSON and plot."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

import swgjax
from swgjax._cli import main


def test_compare_default_runs_all_presets(capsys, tmp_path):
    out_json, out_png = tmp_path / "c.json", tmp_path / "c.png"
    assert main(["compare", "--json", str(out_json), "--plot", str(out_png)]) == 0
    text = capsys.readouterr().out
    for name in swgjax.PRESETS:
        assert f"{name}: 31 of 36 teeth engaged" in text
    assert "interference (14 teeth): 2.57-10.29 deg, 54.00-77.14 deg" in text
    payload = json.loads(out_json.read_text())
    assert set(payload) == {"design", "phi_rad", "methods"}
    assert payload["design"] == swgjax.design_to_dict(swgjax.seed_design())
    assert set(payload["methods"]) == set(swgjax.PRESETS)
    arc = payload["methods"]["arclength"]
    r = swgjax.backlash(swgjax.seed_design())
    assert arc["engaged"] == [bool(e) for e in np.asarray(r.engaged)]
    assert arc["j_plus_mm"][-1] is None
    np.testing.assert_allclose(arc["j_plus_mm"][:31], np.asarray(r.j_plus)[:31], atol=1e-15)
    assert len(payload["phi_rad"]) == 36 and payload["phi_rad"][-1] == pytest.approx(math.pi / 2)
    assert out_png.stat().st_size > 10_000


def test_compare_design_file_and_method_names(capsys, tmp_path):
    path = tmp_path / "d.toml"
    path.write_text('wave_generator = "cosine"\n')
    out_json = tmp_path / "c.json"
    argv = ["compare", "--design", str(path), "--method", "arclength:tip", "--method", "shen", "--flank-samples", "8"]
    assert main(argv + ["--json", str(out_json)]) == 0
    payload = json.loads(out_json.read_text())
    assert list(payload["methods"]) == ["arclength:tip", "shen"]
    assert payload["design"]["wave_generator"] == "cosine"
    d = swgjax.load_design(path)
    r = swgjax.backlash(d, options=swgjax.Options("shen", flank_samples=8))
    np.testing.assert_allclose(payload["methods"]["shen"]["j_minus_mm"][:30], np.asarray(r.j_minus)[:30], atol=1e-15)


def test_bad_method_is_a_clear_cli_error(capsys):
    assert main(["compare", "--method", "arclength:nope"]) == 2
    assert "method='arclength:nope' is invalid" in capsys.readouterr().err


def test_console_script_entry_point():
    out = subprocess.run([sys.executable, "-m", "swgjax", "--help"], capture_output=True, text=True, check=True)
    assert "compare" in out.stdout
