"""The figures of a load curve (built without pyplot, :mod:`swgjax.figures`)."""

from __future__ import annotations

import numpy as np
from matplotlib import colormaps
from matplotlib.cm import ScalarMappable
from matplotlib.colors import Normalize
from matplotlib.figure import Figure

from ..figures import PHI, figure_legend, finish, panels
from ._curve import ARCMIN
from ._load import LoadCurve
from ._report import labelled_states, share, torques

PSI = "hub rotation ψ [arcmin]"
TORQUE = "hub torque T [N·m]"
COLOURS = {1: "tab:blue", -1: "tab:red"}
LABELS = {"T_LM": "$T_{LM}$", "T_1": "$T_1$", "T_2": "$T_2$", "T_R": "$T_R$"}
"""The catalogue torques' names as figure text."""


def _curve_points(curve: LoadCurve, d: int) -> tuple[np.ndarray, np.ndarray]:
    """ψ [arcmin] and T [N·m] of direction d: the branch's states and the catalogue states, by ψ·d."""
    states = [s for _, s in labelled_states(curve, d)]
    return np.array([s.psi for s in states]) * ARCMIN, np.array([s.torque for s in states])


def torque_twist_figure(curve: LoadCurve) -> Figure:
    """T(ψ) both ways with the catalogue's three-segment fit (through (0, 0), (ψ(T_1), T_1),
    (ψ(T_2), T_2), (ψ(T_R), T_R) each way, slopes K_1–K_3) and the knee torques; left to
    ±T_R, right the small loads to ±1.2·T_2 with the lost motion at ±T_LM."""
    fig, axes = panels(1, 2, (12, 6))
    names = torques(curve)
    for ax, limit in zip(axes[0], (None, 1.2 * curve.rating.knee_2)):
        for d in (1, -1):
            psi, T = _curve_points(curve, d)
            keep = slice(None) if limit is None else np.abs(T) <= limit * 1.05
            k = curve.stiffness[0 if d == 1 else 1]
            ax.plot(psi[keep], T[keep], "o-", ms=3.5, color=COLOURS[d], label=f"contact FE, {'+' if d == 1 else '−'} direction")
            knees = [0.0] + [names[n] for n in ("T_1", "T_2", "T_R")]
            fit_psi = [0.0] + [curve.twist[(d, t)] * ARCMIN for t in knees[1:]]
            ax.plot(fit_psi, [d * t for t in knees], "--", lw=1.2, color="k" if d == 1 else "0.45",
                    label=f"catalogue fit {'+' if d == 1 else '−'}: K1–K3 {k[0]:.0f}, {k[1]:.0f}, {k[2]:.0f} N·m/rad")
            ax.plot(fit_psi[1:], [d * t for t in knees[1:]], "D", ms=5, mfc="none", color="k")
        for name, t in names.items():
            if (limit is None and name == "T_LM") or (limit is not None and t > limit):
                continue  # T_LM is the right panel's; the right panel ends below T_R
            for d in (1, -1):
                ax.axhline(d * t, color="0.6", lw=0.7, ls=":")
            ax.annotate(LABELS[name], (0.01, t), xycoords=("axes fraction", "data"), fontsize=9, va="bottom", color="0.3")
        if limit is not None:
            lm = [curve.twist[(d, names["T_LM"])] * ARCMIN for d in (1, -1)]
            ax.plot(lm, [names["T_LM"], -names["T_LM"]], "s", ms=6, color="tab:green", label=f"±$T_{{LM}}$: lost motion {curve.lost_motion * ARCMIN:.3f} arcmin")
            ax.set_ylim(-limit, limit)
            visible = np.concatenate([psi[np.abs(T) <= limit] for psi, T in (_curve_points(curve, d) for d in (1, -1))])
            span = max(abs(visible).max(), max(abs(x) for x in lm))
            ax.set_xlim(-1.1 * span, 1.1 * span)
        finish(ax, PSI, TORQUE, "to ±$T_R$" if limit is None else f"small loads, |T| ≤ {limit:.3g} N·m")
        ax.axvline(0.0, color="0.3", lw=0.8, zorder=1)
    figure_legend(fig, axes[0][1], ncols=2)
    fig.suptitle(f"torque–twist curve: no-load backlash {curve.backlash * ARCMIN:.3f} arcmin, lost motion {curve.lost_motion * ARCMIN:.3f} arcmin")
    return fig


def _loaded_span(curve: LoadCurve, states) -> tuple[float, float]:
    """The range of tooth angles [deg] loaded in any of ``states``, 1 pitch each side."""
    phi = np.degrees(curve.problem.phi)
    loaded = np.flatnonzero(np.any([s.tooth_force > 0 for s in states], axis=0))
    pitch = 360.0 / curve.problem.design.z_flex
    return phi[loaded].min() - pitch, phi[loaded].max() + pitch


def load_share_figure(curve: LoadCurve) -> Figure:
    """Each tooth's share of the hub torque [%] over its angle φ [deg] (the half ring; its
    π-image carries as much), at T_LM, T_1, T_2 and T_R, one panel per direction."""
    fig, axes = panels(1, 2, (12, 4.6))
    phi = np.degrees(curve.problem.phi)
    order = np.argsort(phi)
    for ax, d in zip(axes[0], (1, -1)):
        states = [curve.at[(d, t)] for t in torques(curve).values()]
        for n, (name, t) in enumerate(torques(curve).items()):
            s = curve.at[(d, t)]
            x = np.where(s.tooth_force > 0, share(s), np.nan)
            ax.plot(phi[order], x[order], "o-", ms=3, color=f"C{n}", label=f"{LABELS[name]} = {t:.3g} N·m ({2 * len(s.engaged)} teeth loaded)")
        ax.set_xlim(*_loaded_span(curve, states))
        finish(ax, f"tooth angle {PHI}", "share of the hub torque T per tooth [%]", "+ direction, at +T" if d == 1 else "− direction, at −T")
    figure_legend(fig, axes[0][0], ncols=4)
    fig.suptitle("load share per tooth of the half ring (its π-image carries as much; < 0: on the back flank)")
    return fig


def flank_pressure_figure(curve: LoadCurve) -> Figure:
    """The contact pressure along the flanks [MPa] (contact force per flank length / b at
    the flank edges' Gauss points: the mesh's scale) over the deformed radius of the point
    [mm], at +T_R and −T_R: the Gauss points of each loaded flank of the half ring (not
    joined: the pressure between them is not computed), coloured by the tooth angle, with
    the CS tip circle r_a2. The tip corners' concentrated forces have no pressure: their
    share of the contact force is given."""
    fig, axes = panels(1, 2, (12, 5))
    p = curve.problem.points
    phi = np.degrees(curve.problem.phi)
    states = [curve.at[(d, curve.rating.rated)] for d in (1, -1)]
    gauss = p.weight > 0
    pressed = np.unique(np.concatenate([p.tooth[gauss & (s.point_pressure > 0)] for s in states]))
    colours = Normalize(phi[pressed].min(), phi[pressed].max())
    cmap = colormaps["viridis"]
    for ax, d, s in zip(axes[0], (1, -1), states):
        flanks = 0
        for k in s.engaged:
            for side in (1, -1):
                on = gauss & (p.tooth == k) & (p.side == side)
                if np.any(s.point_pressure[on] > 0):
                    flanks += 1
                    ax.plot(s.point_radius[on], s.point_pressure[on], "o", ms=4, mec="none", color=cmap(colours(phi[k])))
        ax.axvline(curve.problem.ra2, color="0.3", lw=0.9, ls="--", label="CS tip circle $r_{a2}$")
        corner = s.point_force[~gauss].sum() / max(s.point_force.sum(), 1e-300) * 100
        title = f"T = {d * curve.rating.rated:+.3g} N·m: {flanks} flanks pressed, tip corners {corner:.0f} % of the force"
        finish(ax, "radius of the contact point r [mm]", "contact pressure [MPa] (mesh scale)", title)
    axes[0][0].legend(loc="upper left", fontsize=8)
    fig.colorbar(ScalarMappable(colours, cmap), ax=axes[0].tolist(), label=f"tooth angle {PHI}")
    fig.suptitle(f"contact pressure along the flanks at ±$T_R$ (force per flank length / face width b = {curve.problem.contact.face_width.width:g} mm)")
    return fig


def load_figures(curve: LoadCurve) -> dict:
    """{artifact name: Figure} of ``swgjax load``: the torque–twist curve, the load share, the flank pressure."""
    return {"load": torque_twist_figure(curve), "load_share": load_share_figure(curve), "load_flanks": flank_pressure_figure(curve)}
