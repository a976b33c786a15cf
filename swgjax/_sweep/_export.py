"""Sweep output: .npz and CSV files, heatmaps over two variables, and the Pareto plot.

Files use the design-file conventions: variables are named by their TOML keys with
angles in degrees (``pressure_angle_deg``); summary values stay in mm and rad.
Figures are drawn with :class:`matplotlib.figure.Figure` (no pyplot state, no display).
"""

from __future__ import annotations

import csv
import math

import numpy as np
from matplotlib.figure import Figure

from .._design import FILE_UNITS
from .._io import design_to_toml, file_column, file_label, key_of_field, to_file_units
from .._units import UM


def file_columns(values: dict) -> dict[str, np.ndarray]:
    """The design variables under their TOML keys, angles converted to degrees."""
    return {key_of_field(k): to_file_units(k, v) for k, v in values.items()}


def label(name: str) -> str:
    """Axis label of a design variable in file units."""
    return file_label(name)


def save_npz(result, path) -> None:
    """All arrays of a :class:`SweepResult`; variables as ``var_<TOML key>``."""
    arrays = {f"var_{k}": v for k, v in file_columns(result.values).items()}
    arrays.update({f"summary_{k}": v for k, v in result.summary.items()})
    for k, v in (result.per_tooth or {}).items():
        arrays[f"tooth_{k}"] = v
    arrays.update(
        phi=result.phi,
        valid=result.valid,
        invalid_index=np.array([i for i, _ in result.invalid], dtype=np.int64),
        invalid_reason=np.array([r for _, r in result.invalid], dtype=str),
        base_design_toml=np.array(design_to_toml(result.base)),
        method=np.array(result.method),
    )
    np.savez_compressed(path, **arrays)


def save_csv(result, path) -> None:
    """One row per design: index, variables, valid, summary fields, reason if invalid.

    Headers carry units (``min_plus [mm]``, ``module [mm]``; ``pressure_angle_deg`` names
    its own; counts and coefficients have none). Angles converted to degrees are written
    to 12 decimals, so a 15° bound reads 15.0, not 14.999999999999998 (the .npz keeps
    every bit).
    """
    from ._metrics import UNITS

    columns = file_columns(result.values)
    reasons = dict(result.invalid)
    variables = [file_column(k) for k in result.values]
    summary = [f"{k} [{UNITS[k]}]" if k in UNITS else k for k in result.summary]
    header = ["index", *variables, "valid", *summary, "reason"]
    degrees = [FILE_UNITS[k] == "deg" for k in result.values]
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for i in range(len(result.valid)):
            cells = (repr(round(float(v[i]), 12) if deg else float(v[i])) for v, deg in zip(columns.values(), degrees))
            row = [i, *cells, int(result.valid[i])]
            row += [_cell(v[i]) for v in result.summary.values()]
            w.writerow(row + [reasons.get(i, "")])


def _cell(x) -> str:
    if np.issubdtype(np.asarray(x).dtype, np.integer):
        return str(int(x))
    return "" if not math.isfinite(x) else repr(float(x))


def _edges(v: np.ndarray, bins: int) -> np.ndarray:
    """Bin edges: one bin per distinct value for grid data, else ``bins`` equal bins."""
    distinct = np.unique(v)
    if len(distinct) <= bins:
        if len(distinct) == 1:
            return np.array([distinct[0] - 0.5, distinct[0] + 0.5])
        mid = (distinct[1:] + distinct[:-1]) / 2
        return np.concatenate([[2 * distinct[0] - mid[0]], mid, [2 * distinct[-1] - mid[-1]]])
    return np.linspace(v.min(), v.max(), bins + 1)


def binned_mean(x, y, z, x_edges, y_edges) -> np.ndarray:
    """Mean of the finite z per (x, y) bin, NaN for empty bins; shape (len(y)-1, len(x)-1)."""
    ok = np.isfinite(z)
    args = (y[ok], x[ok])
    total, _, _ = np.histogram2d(*args, bins=(y_edges, x_edges), weights=z[ok])
    count, _, _ = np.histogram2d(*args, bins=(y_edges, x_edges))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, total / count, np.nan)


def heatmap_figure(result, x: str, y: str, bins: int | None = None) -> Figure:
    """Min clearance (µm) and interference fraction over variables x and y.

    Each cell shows the mean over the valid designs that fall in it (for a grid over x and
    y alone, exactly one design). Cells without a valid design are blank. Scattered samples
    get ``bins`` cells per axis (default √n / 2, between 4 and 24: about 4 designs a cell).
    """
    n = len(result.valid)
    bins = bins or int(np.clip(round(math.sqrt(n) / 2), 4, 24))
    for name in (x, y):
        if name not in result.values:
            raise ValueError(f"heatmap variable {name!r} is not swept: allowed are {', '.join(result.values)}")
    xv, yv = result.values[x], result.values[y]
    xe, ye = _edges(xv, bins), _edges(yv, bins)
    fields = [
        ("min_clearance", UM, "min clearance, both flanks [µm]", "RdBu"),
        ("interference_fraction", 1.0, "interference fraction of engaged teeth", "magma_r"),
    ]
    fig = Figure(figsize=(11, 4.2), layout="constrained")
    for ax, (field, scale, title, cmap) in zip(fig.subplots(1, 2), fields):
        z = binned_mean(xv, yv, result.summary[field] * scale, xe, ye)
        top = np.nanmax(np.abs(z)) if field == "min_clearance" and np.any(np.isfinite(z)) else 1.0
        kw = dict(vmin=-top if field == "min_clearance" else 0.0, vmax=top)
        mesh = ax.pcolormesh(_display(xe, x), _display(ye, y), z, cmap=cmap, **kw)
        if field == "min_clearance" and np.any(np.isfinite(z)) and np.nanmin(z) < 0 < np.nanmax(z):
            xc, yc = (_display(e, n) for e, n in ((xe, x), (ye, y)))
            ax.contour((xc[1:] + xc[:-1]) / 2, (yc[1:] + yc[:-1]) / 2, z, levels=[0.0], colors="k", linewidths=1.2)
        fig.colorbar(mesh, ax=ax)
        ax.set(xlabel=label(x), ylabel=label(y), title=title)
    fig.suptitle(f"{result.method}: {int(result.valid.sum())} valid of {len(result.valid)} designs")
    return fig


def _display(v, name):
    return to_file_units(name, v)


def pareto_front(cost: np.ndarray, gain: np.ndarray) -> np.ndarray:
    """Indices of the designs not dominated in (low cost, high gain), by increasing cost."""
    ok = np.flatnonzero(np.isfinite(cost) & np.isfinite(gain))
    order = ok[np.lexsort((-gain[ok], cost[ok]))]
    front, best = [], -np.inf
    for i in order:
        if gain[i] > best:
            front.append(i)
            best = gain[i]
    return np.array(front, dtype=np.int64)


def pareto_figure(result, uniformity: str = "spread_plus") -> Figure:
    """Uniformity (lower is better) against min clearance (higher is better), front marked."""
    if uniformity not in result.summary:
        raise ValueError(f"uniformity={uniformity!r} is not a summary field: allowed are {', '.join(result.summary)}")
    spread = uniformity in ("spread_plus", "spread_minus")
    u = result.summary[uniformity] * (UM if spread else 1.0)
    c = result.summary["min_clearance"] * UM
    front = pareto_front(u, c)
    fig = Figure(figsize=(6.5, 4.8), layout="constrained")
    ax = fig.subplots()
    ax.scatter(c, u, s=6, c="0.6", label="designs")
    ax.plot(c[front], u[front], "o-", color="C3", ms=4, label=f"Pareto front ({len(front)})")
    ax.axvline(0.0, color="k", lw=0.8, ls=":")
    ax.set(xlabel="min clearance, both flanks [µm]", ylabel=f"{uniformity} [µm]" if spread else uniformity, title=f"{result.method}: uniformity vs clearance")
    ax.legend()
    return fig


def tolerance_figure(result) -> Figure:
    """Histogram of the Monte Carlo min clearance (µm), nominal and zero marked."""
    x = result.min_clearance[result.valid] * UM
    p, level = result.probability, f"{100 * result.confidence:g}%"
    fig = Figure(figsize=(6.5, 4.2), layout="constrained")
    ax = fig.subplots()
    ax.hist(x, bins=max(10, min(60, int(np.sqrt(len(x))))), color="C0", alpha=0.8)
    ax.axvline(result.nominal["min_clearance"] * UM, color="k", lw=1.2, label="nominal")
    ax.axvline(0.0, color="C3", lw=1.0, ls="--", label="contact")
    ax.set(
        xlabel="min clearance over all teeth, both flanks [µm]",
        ylabel="samples",
        title=f"P(interference) = {p.estimate:.3f}, {level} Wilson [{p.low:.3f}, {p.high:.3f}] (n = {len(x)})",
    )
    ax.legend()
    return fig
