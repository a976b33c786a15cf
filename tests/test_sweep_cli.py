"""``swgjax sweep`` / ``swgjax tolerance`` commands, the Pareto front and the heatmap binning."""

import csv
import math

import numpy as np
import pytest

import swgjax
from swgjax._cli import main
from swgjax._sweep import _figures, _pareto

CONFIG = """
[design]
rim_thickness = 0.3
[variables]
deformation = [0.9, 1.2]
pressure_angle_deg = [18.0, 24.0]
[sweep]
sampler = "grid"
count = 3
method = "linear:tip"
chunk_size = 4
[plots]
heatmaps = [["deformation", "pressure_angle_deg"]]
"""


def test_sweep_command_writes_arrays_csv_and_plots(tmp_path, capsys):
    cfg = tmp_path / "sweep.toml"
    cfg.write_text(CONFIG)
    out = tmp_path / "out"
    assert main(["sweep", "--config", str(cfg), "--out", str(out), "--no-progress"]) == 0
    assert "9 of 9 designs valid" in capsys.readouterr().out
    for name in ("sweep.npz", "sweep.csv", "heatmap_deformation_pressure_angle.png", "pareto.png"):
        assert (out / name).stat().st_size > 0
    data = np.load(out / "sweep.npz")
    direct = swgjax.sweep(
        swgjax.sample({"deformation": (0.9, 1.2), "pressure_angle": (math.radians(18), math.radians(24))}, 3, "grid"), options=swgjax.Options("linear:tip"))
    np.testing.assert_allclose(data["var_pressure_angle_deg"], np.degrees(direct.values["pressure_angle"]), rtol=1e-15)
    np.testing.assert_array_equal(data["summary_min_plus"], direct.summary["min_plus"])
    rows = list(csv.DictReader(open(out / "sweep.csv")))
    assert len(rows) == 9 and float(rows[4]["pressure_angle_deg"]) == pytest.approx(21.0)
    assert float(rows[4]["min_plus"]) == direct.summary["min_plus"][4]
    assert int(rows[4]["engaged"]) == direct.summary["engaged"][4]


@pytest.mark.parametrize(
    "text, match",
    [
        ("[variables]\nw0 = [0.9, 1.2]\n", "not a real design key"),
        ("[variables]\nz_flex = [100, 140]\n", "not a real design key"),
        ("[variables]\ndeformation = [1.2, 0.9]\n", "low < high"),
        ("[variables]\ndeformation = [0.9]\n", "low, high"),
        ("[variables]\ndeformation = [0.9, 1.2]\n[sweep]\ncount = 0\n", "count=0"),
        ("[variables]\ndeformation = [0.9, 1.2]\n[sweep]\nsamples = 4\n", "unknown key"),
        ("[variable]\ndeformation = [0.9, 1.2]\n", "unknown table"),
        ("[variables]\n", "empty"),
        ("[variables]\ndeformation = [0.9, 1.2]\n[metrics]\nu = 'math'\n", "module:callable"),
    ],
)
def test_bad_config_is_a_clear_error(tmp_path, capsys, text, match):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(text)
    assert main(["sweep", "--config", str(cfg), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    assert match in capsys.readouterr().err


def test_tolerance_command(tmp_path, capsys):
    args = ["tolerance", "--samples", "8", "--method", "linear:tip", "--sigma-w0", "0.002", "--sigma-pitch-flex", "0.001"]
    assert main(args + ["--out", str(tmp_path), "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "interference probability 1.0000" in text and "Clopper-Pearson" in text
    for name in ("tolerance.npz", "tolerance.json", "tolerance.png"):
        assert (tmp_path / name).stat().st_size > 0


def test_pareto_front_against_brute_force():
    rng = np.random.default_rng(2)
    cost, gain = rng.random(200), rng.random(200)
    cost[5] = np.nan
    front = set(_pareto.pareto_front(cost, gain).tolist())
    ok = np.isfinite(cost)
    brute = {
        i
        for i in np.flatnonzero(ok)
        if not np.any(ok & (cost <= cost[i]) & (gain >= gain[i]) & ((cost < cost[i]) | (gain > gain[i])))
    }
    assert front == brute


def test_binned_mean_on_a_grid_is_the_grid():
    g = swgjax.sample({"deformation": (0.8, 1.2), "addendum": (0.5, 1.0)}, {"deformation": 4, "addendum": 3}, "grid")
    z = np.arange(12.0)
    x, y = g["deformation"], g["addendum"]
    grid = _figures.binned_mean(x, y, z, *_figures.cell_edges(x, y, bins=24))
    np.testing.assert_array_equal(grid, z.reshape(4, 3).T)  # rows = y, columns = x
