"""``swgjax fem`` and ``swgjax validate``: output, JSON keys, errors."""

import json

import numpy as np
import pytest

import swgjax
from swgjax._cli import main

KEYS = {
    "phi_rad", "j_plus_mm", "j_minus_mm", "j_plus_min_mm", "j_minus_min_mm", "w_mm", "v_mm",
    "theta_v_rad", "phi1_rad", "mu_rad", "rho_mm",
}


def test_fem_command_json_and_inp(tmp_path, capsys):
    out = tmp_path / "fem.json"
    inp = tmp_path / "model.inp"
    assert main(["fem", "--level", "coarse", "--json", str(out), "--inp", str(inp)]) == 0
    text = capsys.readouterr()
    assert "rim von Mises: inner surface max" in text.out and "nonlinear: load 1.000 iteration" in text.err
    data = json.loads(out.read_text())
    assert set(data["fem"]) == {"linear", "nonlinear"}
    for part in data["fem"].values():
        assert set(part) == KEYS
        assert len(part["phi_rad"]) == swgjax.seed_design().z_flex // 4 + 1
    assert data["solver"]["nonlinear"]["relative_residual"] <= 1e-10
    assert data["mesh"]["elements"] == 350 and "total" in data["timings_s"]
    assert "*ELEMENT, TYPE=CPS8" in inp.read_text()


def test_fem_command_rejects_bad_design(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    swgjax.save_design(swgjax.design_from_dict({**swgjax.design_to_dict(swgjax.seed_design()), "z_flex": 142, "z_circular": 144}), path)
    assert main(["fem", "--design", str(path), "--level", "coarse", "--quiet"]) == 2
    assert "z_flex=142" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["fem", "--level", "huge"])


def test_validate_command(tmp_path, capsys):
    out = tmp_path / "v.json"
    figs = tmp_path / "figs"
    assert main(["validate", "--level", "coarse", "--quiet", "--json", str(out), "--plot-dir", str(figs)]) == 0
    text = capsys.readouterr().out
    assert "deviation table" in text and text.count("HELD") == 3
    data = json.loads(out.read_text())
    assert set(data["methods"]) == set(swgjax.PRESETS)
    for part in [*data["methods"].values(), *data["fem"].values()]:
        assert set(part) == KEYS
    assert [r["quantity"] for r in data["deviation"]] == ["w", "v", "mu", "theta_v", "phi_1"]
    assert len(data["verdicts"]) == 3 and all(isinstance(v["held"], bool) for v in data["verdicts"])
    assert len(list(figs.glob("*.png"))) == 3
    # the methods' w is the theory field: ρ − r_m = w(φ) for the displacement method
    w = np.array(data["methods"]["displacement"]["w_mm"])
    phi = np.array(data["methods"]["displacement"]["phi_rad"])
    np.testing.assert_allclose(w, np.asarray(swgjax.displacement(swgjax.seed_design(), phi).w), atol=1e-12)
