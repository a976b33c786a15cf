"""optim FE stage (fidelity = "fem"): the gradient of the FE objective against finite
differences, descent from the analytic optimum, Newton failures, config and CLI errors,
the JSON stages. Coarse mesh and few steps throughout."""

import json

import numpy as np
import pytest

import optim
import swgjax
from optim import config_from_dict
from swgjax._cli import main

CONFIG = config_from_dict({})
COARSE = optim.fe_options(CONFIG.objective.options, resolution="coarse")
X = np.array([0.9268780791481823, 0.6981317007960459 - 1e-3, 0.8342211380866551, 0.357461082284455])
"""Near the analytic optimum of the default study (β just off its upper bound 40°), rad."""


@pytest.mark.slow
def test_fe_objective_gradient_matches_central_differences():
    # 5-point central differences in u (h = 1e-3); the Newton tolerance (1e-10 relative
    # residual) keeps the value noise far below 1e-5 of the differences.
    fun, data = optim.Loss(CONFIG.objective, COARSE), optim.as_data(CONFIG.space)
    optim.fe_teeth(CONFIG.space.design(X), COARSE)  # eager first: meshes the topology
    u = CONFIG.space.from_box(X)
    value, grad, _ = optim.evaluate(fun, u[None], data)
    assert np.isfinite(value[0])

    def f(v):
        return float(optim.evaluate(fun, v[None], data)[0][0])

    for i in (0, 2):  # deformation, addendum
        e = np.eye(len(u))[i] * 1e-3
        fd = (-f(u + 2 * e) + 8 * f(u + e) - 8 * f(u - e) + f(u - 2 * e)) / (12 * e[i])
        assert abs(grad[0, i] - fd) <= 1e-5 * abs(fd), (CONFIG.space.names[i], grad[0, i], fd)


@pytest.mark.slow
def test_cli_fe_stage_descends_from_the_analytic_optimum_and_reports_the_stages(tmp_path, capsys):
    study = tmp_path / "study.toml"
    study.write_text('[optimizer]\nsteps = 20\n\n[fem]\nresolution = "coarse"\nfinal_resolution = "coarse"\nsteps = 4\n')
    js, out = tmp_path / "run.json", tmp_path / "best.toml"
    assert main(["optimize", "--config", str(study), "--fidelity", "fem", "--json", str(js), "--output", str(out)]) == 0
    captured = capsys.readouterr()
    assert "worst clearance" in captured.err and "final FE check" in captured.out
    payload = json.loads(js.read_text())
    assert {"initial", "final", "history", "stages"} == set(payload)
    analytic, fem = payload["stages"]
    assert (analytic["name"], fem["name"]) == ("analytic", "fem") and "coarse mesh, softmin" in fem["model"]
    assert fem["initial"]["design"] == analytic["final"]["design"]  # the FE stage starts at the analytic optimum
    assert fem["final"]["objective"] < fem["initial"]["objective"]  # and lowers the FE objective
    assert len(fem["history"]["objective"]) == fem["steps"] <= 4
    assert payload["final"] == {k: fem["final"][k] for k in ("design", "objective")}
    assert swgjax.design_to_dict(swgjax.load_design(out)) == fem["final"]["design"]  # the FE optimum
    for stage in payload["stages"]:
        assert len(stage["teeth"]["j_plus"]) == len(stage["check"]["j_plus"]) == 36


@pytest.mark.slow
def test_newton_failure_in_the_fe_stage_is_an_error(tmp_path, capsys):
    study = tmp_path / "study.toml"
    study.write_text('[backlash]\nmethod = "arclength:tip"\n[optimizer]\nsteps = 1\nfidelity = "fem"\n[fem]\nresolution = "coarse"\nmax_iterations = 1\n')
    assert main(["optimize", "--config", str(study), "--quiet"]) == 1  # optimize raised swgjax.fem.ConvergenceError
    assert "swgjax optimize: error: FE stage: Newton did not reach the relative residual 1.0e-10 in 1 iterations" in capsys.readouterr().err


@pytest.mark.parametrize(
    "values, message",
    [
        ({"optimizer": {"fidelity": "high"}}, "fidelity='high' is invalid: allowed are analytic, fem"),
        ({"fem": {"resolution": "medium"}}, "[fem] resolution='medium' is invalid: allowed are coarse, default, fine"),
        ({"fem": {"final_resolution": 3}}, "[fem] final_resolution=3 is invalid: allowed are coarse, default, fine"),
        ({"fem": {"levels": 2}}, "[fem]: unknown key(s) levels: allowed are resolution, final_resolution, steps, rtol, max_iterations"),
        ({"fem": {"steps": 0}}, "steps=0"),
    ],
)
def test_config_errors_are_one_line(values, message):
    with pytest.raises(ValueError) as e:
        config_from_dict(values)
    assert message in str(e.value) and "\n" not in str(e.value)


def test_fe_metric_of_the_objective():
    assert COARSE.metric == "softmin" and COARSE.tau == CONFIG.objective.options.tau and not COARSE.masked
    assert optim.fe_options(swgjax.Options("arclength:min")).metric == "min"
    assert optim.fe_options(swgjax.Options("displacement")).metric == "tip"
    with pytest.raises(ValueError, match=r"\[backlash\] method='ivanov' has no FE counterpart"):
        optim.fe_options(swgjax.Options("ivanov"))


def test_cli_bad_fidelity_is_a_one_line_error(capsys):
    assert main(["optimize", "--fidelity", "exact"]) == 2
    err = capsys.readouterr().err
    assert err == "swgjax optimize: error: fidelity='exact' is invalid: allowed are analytic, fem\n"
