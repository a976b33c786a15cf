"""optim drivers on the default study: the seed result, optimality, multi-start, no recompile,
reproducibility, and the CLI outputs."""

import json
import math

import jax.numpy as jnp
import numpy as np
import pytest

import swgjax
from swgjax._cli import main
from optim import Objective, Settings, check, config_from_dict, driver, loss, objective_terms, optimize
from reference import backlash as ref_backlash

CONFIG = config_from_dict({})


@pytest.fixture(scope="module")
def seed_run():
    return optimize(*CONFIG, progress=False)


@pytest.fixture(scope="module")
def checks(seed_run):
    return check(seed_run.initial_design), check(seed_run.design)


def test_seed_result_meets_the_targets(seed_run, checks):
    before, after = checks
    assert before.interfering_plus == 14 and before.within_5um == 7 and before.engaged == 31
    assert after.interference_free  # hard min metric, 256 flank samples, every engaged tooth
    assert after.min_plus >= 0 and after.min_minus >= 0
    assert seed_run.terms["uniformity"] * 5 <= seed_run.initial_terms["uniformity"]
    assert after.within_5um >= 2 * before.within_5um  # the aim: twice the seed's 7
    zone = after.backlash.phi <= math.radians(60) + 1e-12
    assert np.all(after.backlash.engaged[zone])  # the working zone stayed engaged


def test_hard_check_agrees_with_the_numpy_reference(seed_run, checks):
    d = seed_run.design
    params = {name: getattr(d, name) for name in ("module", "z_flex", "z_circular", "pressure_angle", "addendum", "clearance", "shift_flex", "shift_circular", "deformation", "wave_generator", "roller_angle", "rim_thickness")}
    ref = ref_backlash(params, swgjax.tooth_angles(d), "arclength:min", n_samples=2001)
    b = checks[1].backlash
    np.testing.assert_array_equal(ref["engaged_plus"], b.engaged_plus)
    np.testing.assert_allclose(ref["j_plus"][b.engaged_plus], b.j_plus[b.engaged_plus], atol=2e-9)
    np.testing.assert_allclose(ref["j_minus"][b.engaged_minus], b.j_minus[b.engaged_minus], atol=2e-9)


def test_result_is_a_stationary_point(seed_run):
    assert seed_run.reason in ("gradient norm", "relative change")
    # In scaled variables t ∈ [0, 1]; the seed's gradient norm there is ~1e6.
    assert seed_run.projected_grad_norm < 1e-3
    assert set(seed_run.active_bounds) <= {"roller_angle_deg"}  # β may sit at 40° (reported)
    h = seed_run.history
    assert len(h["objective"]) == seed_run.steps and set(h["params"]) == set(CONFIG.space.names)
    assert h["objective"][-1] == pytest.approx(seed_run.objective, rel=1e-12)


def test_multistart_from_16_random_starts_finds_the_same_or_better(seed_run):
    lo, hi = np.array(CONFIG.space.lower), np.array(CONFIG.space.upper)
    points = lo + (hi - lo) * np.random.default_rng(1).uniform(0.02, 0.98, (16, 4))
    multi = optimize(*CONFIG, start_points=points, progress=False)
    assert len(multi.runs.objective) == 16
    assert multi.objective <= seed_run.objective + 1e-6 * abs(seed_run.objective)
    assert multi.runs.objective[multi.best] == multi.objective == np.min(multi.runs.objective)


def test_second_step_does_not_recompile():
    drv = driver(loss(CONFIG.space, CONFIG.objective), "lbfgs", 0.05)
    state = drv.init(jnp.zeros((1, 4)))
    limits = jnp.array([10.0, 1e-6, 1e-12])
    state = drv.step(state, limits)
    size, traces = drv.step._cache_size(), drv.traces
    state = drv.step(drv.step(state, limits), limits)
    assert drv.step._cache_size() == size and drv.traces == traces


def test_same_config_and_seed_give_the_same_result():
    settings = Settings(steps=5, starts=16, seed=7)  # the batch shape of the multi-start test: no new compile
    a = optimize(CONFIG.space, CONFIG.objective, settings, progress=False)
    b = optimize(CONFIG.space, CONFIG.objective, settings, progress=False)
    np.testing.assert_array_equal(a.runs.start, b.runs.start)
    np.testing.assert_array_equal(a.runs.x, b.runs.x)
    c = optimize(CONFIG.space, CONFIG.objective, Settings(steps=5, starts=16, seed=8), progress=False)
    assert not np.array_equal(a.runs.start[1:], c.runs.start[1:])


def test_adam_decreases_the_objective():
    tip = Objective(options=swgjax.Options("arclength:tip", masked=False))  # cheaper to compile; the driver is the subject here
    r = optimize(CONFIG.space, tip, Settings(name="adam", steps=50, learning_rate=0.05), progress=False)
    assert r.objective < r.initial_objective / 10 and r.steps == 50 and r.reason == "max steps"


def test_cli_writes_json_toml_and_plot(tmp_path, capsys):
    study = tmp_path / "study.toml"
    study.write_text("[optimizer]\nsteps = 3\n")
    out, js, png = tmp_path / "final.toml", tmp_path / "run.json", tmp_path / "run.png"
    assert main(["optimize", "--config", str(study), "--no-progress", "--output", str(out), "--json", str(js), "--plot", str(png)]) == 0
    text = capsys.readouterr().out
    assert "per-tooth clearance" in text and "before: 31 of 36 teeth engaged" in text
    payload = json.loads(js.read_text())
    assert set(payload) == {"initial", "final", "history"}
    assert set(payload["initial"]) == set(payload["final"]) == {"design", "objective"}
    assert list(payload["final"]["design"]) == list(swgjax.TOML_KEYS)
    assert len(payload["history"]["objective"]) == 3 and png.stat().st_size > 0
    final = swgjax.load_design(out)
    assert swgjax.design_to_dict(final) == payload["final"]["design"]
    assert main(["compare", "--design", str(out), "--method", "arclength"]) == 0
    terms = {k: float(v) for k, v in objective_terms(swgjax.seed_design()).items()}
    expected = terms["uniformity"] + 10 * terms["interference"] + terms["engagement"] + terms["contact"]
    assert payload["initial"]["objective"] == pytest.approx(expected, rel=1e-9)


def test_cli_bad_config_is_a_clear_error(tmp_path, capsys):
    study = tmp_path / "bad.toml"
    study.write_text("[variables]\naddendum = [1.2, 0.5]\n")
    assert main(["optimize", "--config", str(study)]) == 2
    assert "bounds of addendum=[1.2, 0.5] are invalid" in capsys.readouterr().err
