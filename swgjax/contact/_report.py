"""A load curve as text and as JSON (the ``swgjax load`` report, docs/contact.md §5)."""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import numpy as np

from .._infra._tables import NOT_ENGAGED, json_list, table
from .._infra._units import DEG
from .._io import design_to_dict
from ._curve import ARCMIN
from ._load import LoadCurve
from ._measure import State

SIDES = {1: "plus", -1: "minus"}
"""The JSON key of each direction d."""


class Catalogue(NamedTuple):
    """Typical figures of a catalogue size class, as orders of magnitude (not one gear's data)."""

    source: str
    pitch_diameter: float  # mm
    stiffness: tuple  # (low, high) decade of K_1–K_3, N·m/rad
    lost_motion: float  # order of the lost motion, arcmin


CATALOGUE = Catalogue("Harmonic Drive CSF/CSG catalogue, size 11", 28.0, (1e3, 1e4), 1.0)
"""The catalogue size of the seed's pitch diameter (size 11: 1.1 in), order of magnitude."""


def torques(curve: LoadCurve) -> dict:
    """{name: T} of the catalogue torques, N·m: T_LM, T_1, T_2, T_R."""
    r = curve.rating
    return {"T_LM": r.lost_motion_torque, "T_1": r.knee_1, "T_2": r.knee_2, "T_R": r.rated}


def share(state: State) -> np.ndarray:
    """Each tooth's share of the hub torque T, % (its π-image carries as much; over the ring
    they sum to 100 % less the rollers' part; < 0 on a back flank)."""
    return 50.0 * state.tooth_torque / state.torque if state.torque else np.zeros_like(state.tooth_torque)


def verdict(curve: LoadCurve) -> tuple[bool, str]:
    """(the preload is within the limits, one line): the play or zero backlash, and the preload."""
    p, (plus, minus) = curve.preload, curve.first_contact
    if plus == minus == 0.0:
        play = "zero backlash: preloaded on both flanks"
    elif plus == 0.0 or minus == 0.0:
        play = f"preloaded on the {'+' if plus == 0.0 else '-'} flanks only, play {curve.backlash * ARCMIN:.4f} arcmin"
    else:
        play = f"play: no-load backlash {curve.backlash * ARCMIN:.4f} arcmin"
    if not len(p.state.engaged):
        preload = "no preload (no tooth touches at assembly)"
    elif p.passes:
        preload = f"preload within the limits (inner-surface von Mises {p.state.inner_max:.0f} MPa, roller loads up to {np.max(np.abs(p.state.roller_load), initial=0.0):.0f} N)"
    else:
        preload = "preload beyond the limits: " + "; ".join(p.reasons)
    return p.passes, f"{play}; {preload}"


def labelled_states(curve: LoadCurve, d: int) -> list[tuple[str, State]]:
    """(label, state) of one direction: the branch's states and the catalogue states, by ψ·d."""
    br = curve.branches[0 if d == 1 else 1]
    labels = ["assembly"] + [""] * (len(br.states) - 1)
    if br.first_contact > 0:
        labels[1] = "first contact"
    rows = list(zip(labels, br.states)) + [(name, curve.at[(d, t)]) for name, t in torques(curve).items()]
    return sorted(rows, key=lambda row: d * row[1].psi)


def format_branch(curve: LoadCurve, d: int) -> str:
    """The torque–twist states of direction d: ψ, T, loaded teeth, peak pressure, roller
    loads, von Mises (rim, inner surface, roots), residual and Newton iterations."""
    header = ["state", "psi[arcmin]", "T[N·m]", "teeth", "p_max[MPa]", "rollers[N]", "rim[MPa]", "inner[MPa]", "root[MPa]", "residual", "iter"]
    rows = [
        [
            label,
            f"{s.psi * ARCMIN:+.4f}",
            f"{s.torque:+.4f}",
            str(len(s.engaged)),
            f"{s.peak_pressure:.1f}",
            " ".join(f"{r:+.1f}" for r in s.roller_load) or NOT_ENGAGED,
            f"{s.rim_max:.0f}",
            f"{s.inner_max:.0f}",
            f"{s.root_max:.0f}",
            f"{s.residual:.1e}",
            str(s.iterations),
        ]
        for label, s in labelled_states(curve, d)
    ]
    return table(header, rows, align="l" + "r" * (len(header) - 1))


def format_shares(curve: LoadCurve) -> str:
    """Per tooth loaded at any catalogue torque: its share of T (%) at each, both ways."""
    names = list(torques(curve))
    states = [curve.at[(d, t)] for d in (1, -1) for t in torques(curve).values()]
    shares = [share(s) for s in states]
    loaded = sorted(set().union(*(s.engaged.tolist() for s in states)), key=lambda k: curve.problem.phi[k])
    rows = [
        [f"{curve.problem.phi[k] * DEG:+.2f}", *(f"{x[k]:.1f}" if s.tooth_force[k] > 0 else NOT_ENGAGED for s, x in zip(states, shares))]
        for k in loaded
    ]
    rows.append(["ring", *(f"{2 * x.sum():.1f}" for x in shares)])
    header = ["phi[deg]", *(f"+{n}[%]" for n in names), *(f"-{n}[%]" for n in names)]
    return table(header, rows, groups=[("", 1), ("share of +T", len(names)), ("share of -T", len(names))])


def format_preload(curve: LoadCurve) -> str:
    """The assembly at ψ = 0: contact forces, roller loads, stresses, the interference absorbed."""
    p, phi = curve.preload, curve.problem.phi
    s = p.state
    forces = (
        f"contact force {2 * s.tooth_force.sum():.1f} N on {2 * len(s.engaged)} teeth (largest {s.tooth_force.max():.1f} N at "
        f"{phi[int(np.argmax(s.tooth_force))] * DEG:+.2f} deg)" if len(s.engaged) else "no contact force"
    )
    return (
        f"preload at assembly: {forces}; interference absorbed {p.interference * 1e3:.3f} µm; roller loads "
        + " ".join(f"{r:+.1f}" for r in s.roller_load) + " N; von Mises rim "
        f"{s.rim_max:.0f}, inner surface {s.inner_max:.0f}, roots {s.root_max:.0f} MPa "
        f"(limits: inner {curve.problem.contact.stress_limit:g} MPa, rollers {curve.problem.contact.bearing_limit:g} N)"
    )


def format_torques(curve: LoadCurve) -> str:
    """At T_LM, T_1, T_2, T_R both ways: the twist, the loaded teeth (of the full ring) and
    the most loaded tooth's share of T with its angle."""
    rows = []
    for name, t in torques(curve).items():
        cells = [name, f"{t:.4g}"]
        for d in (1, -1):
            s = curve.at[(d, t)]
            k = int(np.argmax(share(s)))
            cells += [f"{curve.twist[(d, t)] * ARCMIN:+.4f}", str(2 * len(s.engaged)), f"{share(s)[k]:.1f}", f"{curve.problem.phi[k] * DEG:+.2f}"]
        rows.append(cells)
    header = ["torque", "T[N·m]", *(["psi[arcmin]", "teeth", "top tooth[%]", "at[deg]"] * 2)]
    return table(header, rows, groups=[("", 2), ("at +T", 4), ("at -T", 4)])


def format_catalogue(curve: LoadCurve, c: Catalogue = CATALOGUE) -> str:
    """The design's K_1–K_3 and lost motion beside the orders of magnitude of ``c``, and
    what a 2D ring leaves out."""
    d = curve.problem.design
    k = np.array(curve.stiffness)
    lm = curve.lost_motion * ARCMIN
    decade = "within" if c.stiffness[0] <= k.min() and k.max() <= c.stiffness[1] else "outside"
    return "\n".join(
        [
            f"beside a catalogue size of similar pitch diameter ({c.source}, d ≈ {c.pitch_diameter:g} mm; this design "
            f"d = {float(d.module * d.z_flex):.1f} mm); the published values are typical catalogue values for that size class, "
            "quoted here as orders of magnitude:",
            f"  K1-K3: catalogue of order 1e{math.log10(c.stiffness[0]):.0f}-1e{math.log10(c.stiffness[1]):.0f} N·m/rad; this design "
            f"{k.min():.0f}-{k.max():.0f} N·m/rad ({decade} that decade)",
            f"  lost motion: catalogue of order {c.lost_motion:g} arcmin; this design {lm:.2f} arcmin "
            f"(of which the no-load backlash {curve.backlash * ARCMIN:.2f} arcmin)",
            "  a 2D ring cannot capture the 3D cup (its bending and coning under torque), the WG bearing's compliance "
            "or the CS's own compliance: each makes the real gear softer than this model",
        ]
    )


def format_curve(design_name: str, curve: LoadCurve) -> str:
    """The whole report: settings, summary and verdict, the states per direction, the shares."""
    c, r = curve.problem.contact, curve.rating
    res = c.resolution if isinstance(c.resolution, str) else "custom"
    head = (
        f"{design_name}: contact FE on the {res} mesh, face width b = {c.face_width.width:g} mm, cup length {c.face_width.length:g} mm; "
        f"T_R = {r.rated:g} N·m, T_1 = {r.knee_1:g} N·m, T_2 = {r.knee_2:g} N·m, T_LM = {r.lost_motion_torque:.4g} N·m"
    )
    blocks = [head, curve.summary(), format_preload(curve), f"verdict: {verdict(curve)[1]}"]
    blocks += ["", "the catalogue torques: twist, loaded teeth of the ring, the most loaded tooth's share of T (%) and its angle", format_torques(curve)]
    blocks += ["", format_catalogue(curve)]
    for d in (1, -1):
        blocks += ["", f"direction {d:+d}: the states from assembly to {d * r.rated:+g} N·m (teeth: of the half ring; peak pressure at the mesh's scale)", format_branch(curve, d)]
    blocks += ["", "load share per tooth of the half ring (its π-image carries as much), % of the hub torque T; ring: the sum over the ring (the rollers carry the rest)", format_shares(curve)]
    return "\n".join(blocks)


def _number(x):
    x = float(x)
    return x if math.isfinite(x) else None


def state_payload(s: State) -> dict:
    """A :class:`State` as JSON (units in the keys; per tooth: the half ring's teeth, as ``tooth_phi_deg``)."""
    return {
        "psi_arcmin": s.psi * ARCMIN,
        "torque_Nm": s.torque,
        "contact_torque_Nm": s.contact_torque,
        "roller_torque_Nm": s.roller_torque,
        "engaged_teeth": len(s.engaged),
        "tooth_force_N": json_list(s.tooth_force),
        "tooth_torque_Nm": json_list(s.tooth_torque),
        "tooth_share_percent": json_list(share(s)),
        "peak_pressure_MPa": s.peak_pressure,
        "roller_load_N": json_list(s.roller_load),
        "rim_von_mises_MPa": _number(s.rim_max),
        "inner_von_mises_MPa": _number(s.inner_max),
        "root_von_mises_MPa": _number(s.root_max),
        "penetration_mm": s.penetration,
        "residual": s.residual,
        "iterations": s.iterations,
    }


def load_payload(design, curve: LoadCurve) -> dict:
    """The ``--json`` payload: design, settings, the catalogue quantities, the verdict, every state."""
    c, r = curve.problem.contact, curve.rating
    contact = {k: v for k, v in dataclasses.asdict(c).items() if k not in ("face_width", "material", "resolution")}
    contact |= {
        "resolution": c.resolution if isinstance(c.resolution, str) else c.resolution._asdict(),
        "face_width_mm": c.face_width.width,
        "cup_length_mm": c.face_width.length,
        "E_MPa": c.material.E,
        "nu": c.material.nu,
    }
    passed, text = verdict(curve)
    names = torques(curve)
    return {
        "design": design_to_dict(design),
        "contact": contact,
        "rating_Nm": names,
        "backlash_arcmin": curve.backlash * ARCMIN,
        "first_contact_arcmin": {SIDES[d]: curve.first_contact[k] * ARCMIN for k, d in enumerate((1, -1))},
        "lost_motion_arcmin": curve.lost_motion * ARCMIN,
        "twist_arcmin": {SIDES[d]: {n: curve.twist[(d, t)] * ARCMIN for n, t in names.items()} for d in (1, -1)},
        "stiffness_Nm_per_rad": {SIDES[d]: list(k) for d, k in zip((1, -1), curve.stiffness)},
        "preload": {
            "passes": curve.preload.passes,
            "reasons": list(curve.preload.reasons),
            "interference_mm": curve.preload.interference,
            "state": state_payload(curve.preload.state),
        },
        "verdict": {"preload_within_limits": passed, "text": text},
        "catalogue": {"source": CATALOGUE.source, "pitch_diameter_mm": CATALOGUE.pitch_diameter, "order_of_magnitude": True,
                      "stiffness_Nm_per_rad": list(CATALOGUE.stiffness), "lost_motion_arcmin": CATALOGUE.lost_motion},
        "tooth_phi_deg": json_list(curve.problem.phi * DEG),
        "branches": {SIDES[br.direction]: [state_payload(s) for s in br.states] for br in curve.branches},
        "at": {SIDES[d]: {n: state_payload(curve.at[(d, t)]) for n, t in names.items()} for d in (1, -1)},
    }
