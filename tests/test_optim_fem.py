"""optim FE stage ([model] kind = "fem"): the gradient of the FE objective against finite
differences, descent from the analytic optimum, Newton failures, config and CLI errors,
the JSON stages. Coarse mesh and few steps throughout."""

import dataclasses
import json

import numpy as np
import pytest

import optim
import swgjax
from cli_helpers import parser_error
from optim import config_from_dict
from swgjax._cli import build_parser, main

CONFIG = config_from_dict({})
COARSE = swgjax.FE(metric="softmin", tau=CONFIG.objective.model.tau, resolution="coarse", masked=False)
FE_OBJECTIVE = dataclasses.replace(CONFIG.objective, model=COARSE)
X = np.array([0.9268780791481823, 0.6981317007960459 - 1e-3, 0.8342211380866551, 0.357461082284455])
"""Near the analytic optimum of the default study (β just off its upper bound 40°), rad."""


@pytest.mark.slow
def test_fe_objective_gradient_matches_central_differences():
    # 5-point central differences in u (h = 1e-3); the Newton tolerance (1e-10 relative
    # residual) keeps the value noise far below 1e-5 of the differences.
    fun, data = optim.Loss(FE_OBJECTIVE), optim.as_data(CONFIG.space)
    optim.teeth(CONFIG.space.design(X), COARSE)  # eager first: meshes the topology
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
    study.write_text(
        '[model]\nkind = "fem"\nmetric = "softmin"\nresolution = "coarse"\n\n[optimizer]\nsteps = 20\n\n'
        '[fe_stage]\ncheck_resolution = "coarse"\nsteps = 4\n'
    )
    js, out = tmp_path / "run.json", tmp_path / "best.toml"
    assert main(["optimize", "--config", str(study), "--json", str(js), "--output", str(out)]) == 0
    captured = capsys.readouterr()
    assert "worst clearance" in captured.err and "final FE check" in captured.out
    payload = json.loads(js.read_text())
    assert {"initial", "final", "history", "stages"} == set(payload)
    analytic, fem = payload["stages"]
    assert (analytic["name"], fem["name"]) == ("analytic", "fem") and "coarse mesh, softmin" in fem["model"]
    assert analytic["model"] == "arclength:softmin"  # the analytic counterpart of the FE model
    assert fem["initial"]["design"] == analytic["final"]["design"]  # the FE stage starts at the analytic optimum
    assert fem["final"]["objective"] < fem["initial"]["objective"]  # and lowers the FE objective
    assert len(fem["history"]["objective"]) == fem["steps"] <= 4
    assert payload["final"] == {k: fem["final"][k] for k in ("design", "objective")}
    # the FE optimum: the file holds degrees, read back through radians (to an ulp)
    written = swgjax.design_to_dict(swgjax.load_design(out))
    assert written.keys() == fem["final"]["design"].keys()
    for key, value in fem["final"]["design"].items():
        assert written[key] == (pytest.approx(value, rel=1e-15) if isinstance(value, float) else value), key
    for stage in payload["stages"]:
        assert len(stage["teeth"]["j_plus"]) == len(stage["check"]["j_plus"]) == 36


@pytest.mark.slow
def test_newton_failure_in_the_fe_stage_is_an_error(tmp_path, capsys):
    study = tmp_path / "study.toml"
    study.write_text('[model]\nkind = "fem"\nmetric = "tip"\nresolution = "coarse"\nmax_iterations = 1\n[optimizer]\nsteps = 1\n')
    assert main(["optimize", "--config", str(study), "--quiet"]) == 1  # optimize raised swgjax.fem.ConvergenceError
    assert "swgjax optimize: error: FE stage: Newton did not reach the relative residual 1.0e-10 in 1 iterations" in capsys.readouterr().err


@pytest.mark.parametrize(
    "values, message",
    [
        ({"optimizer": {"fidelity": "fem"}}, '[optimizer] fidelity is replaced by [model] kind = "analytic" | "fem"'),
        ({"model": {"kind": "exact"}}, "[model] kind='exact' is invalid: allowed are 'analytic', 'fem'"),
        ({"model": {"kind": "fem", "resolution": "medium"}}, "resolution='medium' is invalid: allowed are coarse, default, fine"),
        ({"model": {"kind": "fem", "steps": 2}}, "[model]: steps is renamed load_steps"),
        ({"model": {"kind": "fem", "method": "shen"}}, "[model]: unknown key(s) method: allowed are metric, flank_samples"),
        ({"model": {"kind": "fem", "masked": True}}, "masked=True is invalid: the objective always uses masked = false"),
        ({"model": {"kind": "fem"}, "robust": {"w0": 0.002}}, '[robust] needs [model] kind = "analytic"'),
        ({"fem": {"resolution": "coarse"}}, "[fem] is replaced: the FE model's settings"),
        ({"backlash": {"method": "shen"}}, "[backlash] is renamed [model]"),
        ({"fe_stage": {"check_resolution": 3}}, "[fe_stage] check_resolution=3 is invalid: allowed are coarse, default, fine"),
        ({"fe_stage": {"final_resolution": "fine"}}, "[fe_stage] final_resolution is renamed check_resolution"),
        ({"fe_stage": {"levels": 2}}, "[fe_stage]: unknown key(s) levels: allowed are steps, rtol, check_resolution"),
        ({"fe_stage": {"steps": 0}}, "steps=0"),
    ],
)
def test_config_errors_are_one_line(values, message):
    with pytest.raises(ValueError) as e:
        config_from_dict(values)
    assert message in str(e.value) and "\n" not in str(e.value)


def test_fe_model_of_the_config_and_its_analytic_counterpart():
    config = config_from_dict({"model": {"kind": "fem", "metric": "min", "resolution": "coarse", "load_steps": 3}})
    assert config.objective.model == swgjax.FE(metric="min", resolution="coarse", load_steps=3, masked=False)
    assert optim.analytic_counterpart(config.objective.model) == swgjax.Analytic("arclength:min", masked=False)
    assert optim.analytic_counterpart(COARSE) == swgjax.Analytic("arclength:softmin", tau=COARSE.tau, masked=False)
    assert optim.analytic_counterpart(CONFIG.objective.model) is CONFIG.objective.model


def test_cli_model_override_keeps_the_metric_and_tau():
    from optim._cli import _config

    args = build_parser().parse_args(["optimize", "--model", "fem"])
    model = _config(args).objective.model
    assert model == swgjax.FE(metric="softmin", tau=CONFIG.objective.model.tau, masked=False)
    args = build_parser().parse_args(["optimize", "--model", "analytic"])
    assert _config(args).objective.model == CONFIG.objective.model


def test_cli_renamed_and_bad_model_flags(capsys):
    assert parser_error(capsys, ["optimize", "--fidelity", "fem"]).endswith("--fidelity was renamed: use --model")
    assert "invalid choice: 'exact'" in parser_error(capsys, ["optimize", "--model", "exact"])
