"""Text tables and the JSON payload of the FEM model and the validation study."""

from __future__ import annotations

import math

import numpy as np

from .._cli_common import json_list
from .._io import design_to_dict
from ._compare import OWN_FEM_METRIC, SPLIT_DEG, UM, linear_vs_nonlinear, method_errors

ARRAY_KEYS = (
    ("phi_rad", "phi"), ("j_plus_mm", "j_plus"), ("j_minus_mm", "j_minus"),
    ("j_plus_min_mm", "j_plus_min"), ("j_minus_min_mm", "j_minus_min"), ("w_mm", "w"),
    ("v_mm", "v"), ("theta_v_rad", "theta_v"), ("phi1_rad", "phi1"), ("mu_rad", "mu"), ("rho_mm", "rho"),
)
"""(JSON key, ToothResults field) of the per-tooth arrays (null where not engaged)."""


def arrays(res) -> dict:
    return {key: json_list(getattr(res, field)) for key, field in ARRAY_KEYS}


def _stress(s) -> dict:
    return {
        "inner_surface_max_mpa": s.inner_max, "inner_surface_theta_rad": s.inner_at_theta,
        "inner_surface_mpa": json_list(s.inner), "inner_surface_points_theta_rad": json_list(s.inner_theta),
        "gauss_max_mpa": s.max, "gauss_max_theta_rad": s.at_theta, "gauss_max_r_mm": s.at_radius,
    }


def format_stress(name, s) -> str:
    """The rim stress lines: the converged inner-surface value and the singular corner value."""
    return (
        f"{name} rim von Mises: inner surface max {s.inner_max:.1f} MPa at Theta = "
        f"{math.degrees(s.inner_at_theta):.2f} deg (bending stress of assembly); max over rim Gauss "
        f"points {s.max:.1f} MPa at Theta = {math.degrees(s.at_theta):.2f} deg, r = {s.at_radius:.4f} mm "
        "(sharp tooth-root corner without fillet: singular, grows with refinement)"
    )


def _history(sol) -> list:
    return [s._asdict() for s in sol.history]


def fem_payload(design, mesh, solutions: dict, results: dict, stress: dict, timings: dict) -> dict:
    """JSON of the FEM part: per-tooth arrays per solve, mesh, residuals, stress, timings."""
    return {
        "design": design_to_dict(design),
        "mesh": mesh.stats(),
        "fem": {k: arrays(r) for k, r in results.items()},
        "solver": {
            k: {"relative_residual": s.history[-1].residual, "history": _history(s), "timings_s": s.timings}
            for k, s in solutions.items()
        },
        "rim_von_mises": {k: _stress(s) for k, s in stress.items()},
        "timings_s": timings,
    }


def study_payload(study, deviation, verdicts) -> dict:
    """JSON of ``swgjax validate``: the FEM part plus every method, the table and verdicts."""
    out = fem_payload(
        study.design, study.mesh, {"linear": study.linear, "nonlinear": study.nonlinear},
        study.fem, study.stress, study.timings,
    )
    out["methods"] = {n: arrays(r) for n, r in study.methods.items()}
    out["deviation"] = deviation
    out["clearance_error_mm"] = {n: e._asdict() for n, e in method_errors(study).items()}
    out["linear_vs_nonlinear_mm"] = linear_vs_nonlinear(study)
    out["verdicts"] = verdicts
    return out


def _um(x) -> str:
    return f"{x * UM:9.3f}" if np.isfinite(x) else f"{'-':>9}"


def format_teeth(res) -> str:
    """Per-tooth FEM table (µm, 1e-4 rad)."""
    lines = [
        f"{'phi[deg]':>9} {'j+tip':>9} {'j-tip':>9} {'j+min':>9} {'j-min':>9} {'w[um]':>9} {'v[um]':>9} "
        f"{'th_v[1e-4]':>10} {'mu[1e-4]':>9}"
    ]
    for k, p in enumerate(res.phi):
        lines.append(
            f"{math.degrees(p):9.3f} {_um(res.j_plus[k])} {_um(res.j_minus[k])} {_um(res.j_plus_min[k])} "
            f"{_um(res.j_minus_min[k])} {_um(res.w[k])} {_um(res.v[k])} {res.theta_v[k] * 1e4:10.4f} "
            f"{res.mu[k] * 1e4:9.4f}"
        )
    return "\n".join(lines)


def format_solver(name, sol) -> str:
    t = sol.timings
    return (
        f"{name}: relative residual {sol.history[-1].residual:.2e} after {len(sol.history)} iterates; "
        f"assembly {t['assembly']:.2f} s, solve {t['solve']:.2f} s, total {t['total']:.2f} s"
    )


def format_deviation(rows, title) -> str:
    lines = [title, f"{'quantity':<13} {'method':<13} {'theory range':>26} {'FEM range':>26} {'max dev':>11} {'at phi':>8}"]
    for r in rows:
        fmt = "{:.3f}" if r["unit"] == "um" else "{:.4e}"
        theory, fem = (f"{fmt.format(a[0])} .. {fmt.format(a[1])}" for a in (r["theory_range"], r["fem_range"]))
        lines.append(
            f"{r['quantity'] + ' [' + r['unit'] + ']':<13} {r['method']:<13} {theory:>26} "
            f"{fem:>26} {fmt.format(r['max_deviation']):>11} {r['phi_deg']:7.2f}d"
        )
    return "\n".join(lines)


def format_errors(study) -> str:
    lines = [
        "clearance error |j_method - j_FEM| (nonlinear FEM), um; own metric / min metric for all:",
        f"{'method':<13} {'FEM metric':>10} {'max':>8} {'rms':>8} {'at phi':>8} "
        f"{'<=' + str(int(SPLIT_DEG)) + 'deg':>8} {'>' + str(int(SPLIT_DEG)) + 'deg':>8} | {'min max':>8} {'min rms':>8}",
    ]
    lfl = method_errors(study, like_for_like=True)
    for n, e in method_errors(study).items():
        lines.append(
            f"{n:<13} {OWN_FEM_METRIC[n]:>10} {e.max * UM:8.3f} {e.rms * UM:8.3f} {math.degrees(e.phi_at_max):7.2f}d "
            f"{e.max_low * UM:8.3f} {e.max_high * UM:8.3f} | "
            + (f"{lfl[n].max * UM:8.3f} {lfl[n].rms * UM:8.3f}" if n in lfl else f"{'-':>8} {'-':>8}")
        )
    return "\n".join(lines)


def format_linear_vs_nonlinear(study) -> str:
    d = linear_vs_nonlinear(study)
    parts = []
    for key, v in d.items():
        val = f"{v['signed'] * UM:+.4f} um" if key in ("j_tip", "j_min", "w", "v", "rho") else f"{v['signed']:+.3e} rad"
        parts.append(f"{key} {val} at {v['phi_deg']:.1f} deg")
    return "nonlinear - linear FEM, largest difference: " + "; ".join(parts)


def format_verdicts(verdicts) -> str:
    return "\n".join(f"[{'HELD' if v['held'] else 'NOT HELD'}] {v['claim']}: {v['text']}" for v in verdicts)

