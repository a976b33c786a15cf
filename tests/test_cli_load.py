"""The ``swgjax load`` command: one coarse curve of the profile optimum, its report, JSON
and artifacts against the definitions of ``swgjax.load_curve``; bad inputs first."""

import contextlib
import io
import json
import math
from pathlib import Path

import pytest
from cli_helpers import one_line_error, option_help, visible_options

import swgjax
from swgjax._cli import main

OPTIMUM = Path(__file__).resolve().parents[1] / "examples" / "profile_optimum.toml"
ARCMIN = 180.0 * 60.0 / math.pi  # arcmin per rad
NAMES = ("T_LM", "T_1", "T_2", "T_R")
ARTIFACTS = ["load.json", "load.png", "load.txt", "load_flanks.png", "load_share.png"]


@pytest.fixture(scope="module")
def curve():
    """The one coarse curve of this module (about a minute on 2 free cores)."""
    return swgjax.load_curve(swgjax.load_design(OPTIMUM), swgjax.Contact(resolution="coarse"))


@pytest.fixture(scope="module")
def run(curve, tmp_path_factory):
    """(stdout, the --json payload, the --out folder, the --plot file) of ``swgjax load`` on
    the profile optimum at --resolution coarse, its solve being ``curve`` (the same inputs)."""

    def solved(design, contact, rating, progress=None):
        assert (swgjax.design_to_dict(design), contact, rating) == (swgjax.design_to_dict(curve.problem.design), curve.problem.contact, curve.rating)
        return curve

    tmp = tmp_path_factory.mktemp("load")
    argv = ["load", "--design", str(OPTIMUM), "--resolution", "coarse", "--quiet"]
    argv += ["--json", str(tmp / "c.json"), "--plot", str(tmp / "c.png"), "--out", str(tmp / "out")]
    out = io.StringIO()
    with pytest.MonkeyPatch.context() as mp, contextlib.redirect_stdout(out):
        mp.setattr("swgjax.contact._load.load_curve", solved)
        assert main(argv) == 0
    return out.getvalue(), json.loads((tmp / "c.json").read_text()), tmp / "out", tmp / "c.png"


def test_json_quantities_follow_the_catalogue_definitions(curve, run):
    _, p, _, _ = run
    T = p["rating_Nm"]
    assert list(T) == list(NAMES) and T["T_LM"] == pytest.approx(0.04 * T["T_R"])
    psi = p["twist_arcmin"]
    assert p["lost_motion_arcmin"] == pytest.approx(psi["plus"]["T_LM"] - psi["minus"]["T_LM"], rel=1e-12)
    for side, d in (("plus", 1), ("minus", -1)):
        t1, t2, tr = (d * psi[side][n] / ARCMIN for n in ("T_1", "T_2", "T_R"))
        k = (T["T_1"] / t1, (T["T_2"] - T["T_1"]) / (t2 - t1), (T["T_R"] - T["T_2"]) / (tr - t2))
        assert p["stiffness_Nm_per_rad"][side] == pytest.approx(k, rel=1e-10)
        for n in NAMES:  # the state at each catalogue torque carries it, at its twist
            state = p["at"][side][n]
            assert state["torque_Nm"] == pytest.approx(d * T[n], abs=1e-6 * T["T_R"])
            assert state["psi_arcmin"] == pytest.approx(psi[side][n], rel=1e-12)
            assert 2 * sum(state["tooth_share_percent"]) == pytest.approx(100.0 * state["contact_torque_Nm"] / state["torque_Nm"], rel=1e-9)
        states = p["branches"][side]
        assert states[0]["psi_arcmin"] == 0.0 and abs(states[-1]["torque_Nm"]) >= T["T_R"]
    first = p["first_contact_arcmin"]
    assert p["backlash_arcmin"] == pytest.approx(first["plus"] + first["minus"], rel=1e-12)
    assert first["plus"] == pytest.approx(0.6509, abs=2e-3) and first["minus"] == pytest.approx(first["plus"], abs=1e-3)  # docs/contact.md §4
    assert p["lost_motion_arcmin"] == pytest.approx(2.17, abs=0.05)
    assert p["preload"]["passes"] is True and p["preload"]["state"]["engaged_teeth"] == 0  # clear at assembly
    assert p["verdict"]["preload_within_limits"] is True and p["contact"]["resolution"] == "coarse"
    assert p["lost_motion_arcmin"] == pytest.approx(curve.lost_motion * ARCMIN, rel=1e-12)  # the JSON is the curve's
    assert p["stiffness_Nm_per_rad"]["minus"] == pytest.approx(curve.stiffness[1], rel=1e-12)


def test_report_and_artifacts(run):
    text, payload, out, plot = run
    assert sorted(q.name for q in out.iterdir()) == ARTIFACTS
    assert json.loads((out / "load.json").read_text()) == payload
    assert all((out / name).stat().st_size > 20_000 for name in ARTIFACTS if name.endswith(".png")) and plot.stat().st_size > 20_000
    assert (out / "load.txt").read_text().startswith("profile_optimum.toml: contact FE on the coarse mesh")
    lm = payload["lost_motion_arcmin"]
    for phrase in (f"{lm:.4f} arcmin", "preload at assembly: no contact force", "verdict: play", "Harmonic Drive CSF/CSG catalogue, size 11",
                   "typical catalogue values for that size class", "the 3D cup", "WG bearing", "CS's own compliance", "top tooth[%]"):
        assert phrase in text, phrase
    for n in NAMES:  # the table of the catalogue torques: the twists both ways
        row = next(line for line in text.splitlines() if line.split()[:2] == [n, f"{payload['rating_Nm'][n]:.4g}"])
        assert f"{payload['twist_arcmin']['plus'][n]:+.4f}" in row and f"{payload['twist_arcmin']['minus'][n]:+.4f}" in row


@pytest.mark.parametrize(
    "argv, config, phrase",
    [
        (["--rated-torque", "-1"], None, "--rated-torque: rated=-1.0 is invalid: allowed is a finite number > 0 N·m"),
        (["--rated-torque", "1.5"], None, "knee_1=0.8, knee_2=2.0, rated=1.5 N·m are invalid: allowed is knee_1 < knee_2 < rated"),
        ([], "[rating]\nknee_1 = 3.0\nknee_2 = 2.0\n", "c.toml: [rating]: knee_1=3.0, knee_2=2.0, rated=8.9 N·m are invalid"),
        (["--resolution", "fine-ish"], None, "--resolution: resolution='fine-ish' is invalid: allowed are"),
        ([], "[contact]\nstep = 4\n", "c.toml: [contact]: unknown key(s) step"),
        (["--face-width", "0"], None, "--face-width: width=0.0"),
    ],
)
def test_bad_inputs_are_one_line_errors_before_any_computation(tmp_path, capsys, monkeypatch, argv, config, phrase):
    monkeypatch.setattr("swgjax.contact._load.load_curve", lambda *a, **k: pytest.fail("computation started"))
    if config is not None:
        (tmp_path / "c.toml").write_text(config)
        argv = argv + ["--config", str(tmp_path / "c.toml")]
    assert phrase in one_line_error(capsys, ["load", *argv])


def test_help_lists_every_option_and_the_outputs(capsys):
    text, entries = option_help("load", capsys)
    assert set(visible_options("load")) == set(entries)
    assert all(len(entries[o]) > 10 for o in entries)
    for name in ARTIFACTS:
        assert name in text


def test_review_load_verdict_is_opt_in_and_reports_the_curve(curve, monkeypatch, capsys, tmp_path):
    from swgjax._cli._review import settings_from_config
    from swgjax._review import _checks
    from swgjax._review._review import CHECKS

    assert swgjax.ReviewSettings().load is False and all(check is not _checks.load for _, check in CHECKS)  # opt-in
    s = settings_from_config({"review": {"load": True, "fe_resolution": "coarse"}, "rating": {"rated": 8.9}}, "c.toml")
    assert s.load is True and s.rating == curve.rating
    monkeypatch.setattr("swgjax.contact._load.load_curve", lambda design, contact, rating: curve)
    v = _checks.load(curve.problem.design, s)
    assert v.passed is True and v.data["lost_motion_arcmin"] == pytest.approx(curve.lost_motion * ARCMIN, rel=1e-12)
    assert f"lost motion {curve.lost_motion * ARCMIN:.3f} arcmin" in v.figure and "K1" in v.figure
    (tmp_path / "c.toml").write_text("[rating]\nrated = -1\n")
    assert "c.toml: [rating]: rated=-1 is invalid" in one_line_error(capsys, ["review", "--config", str(tmp_path / "c.toml")])

