"""The gear under load, from assembly to the rated torque both ways (docs/contact.md §3)."""

from __future__ import annotations

from typing import Callable, NamedTuple

from ._curve import ARCMIN, Branch, assemble, branch, twist_at
from ._measure import State, measure
from ._problem import Problem, problem
from ._settings import Contact, Rating


class Preload(NamedTuple):
    """The assembled gear at ψ = 0 (docs/contact.md §3)."""

    state: State  # the contact forces, roller loads and stresses of the assembly
    interference: float  # deepest interference of the ring without the CS, mm (0: none)
    passes: bool  # inner-surface stress and every roller load within the Contact's limits
    reasons: tuple  # str per exceeded limit


class LoadCurve(NamedTuple):
    """The torque–twist curve and the catalogue quantities of one design (rad, N·m)."""

    preload: Preload
    branches: tuple  # (Branch +, Branch −): the states from ψ = 0 outwards
    first_contact: tuple  # (ψ_+, ψ_−) ≥ 0, rad: the no-load play on each side (0 with preload)
    twist: dict  # {(d, T): ψ} at d·T for T in T_LM, T_1, T_2, T_R, d = ±1, rad (signed)
    lost_motion: float  # ψ(+T_LM) − ψ(−T_LM), rad
    stiffness: tuple  # ((K_1, K_2, K_3) of +, of −), N·m/rad
    rating: Rating
    at: dict  # {(d, T): State} at d·T, the states of ``twist``
    problem: Problem  # the static data: the teeth's angles ``phi`` and the candidate ``points``

    @property
    def backlash(self) -> float:
        """The no-load backlash ψ_+ + ψ_−, rad."""
        return self.first_contact[0] + self.first_contact[1]

    def summary(self) -> str:
        """A few lines: play, lost motion, stiffness, preload."""
        k = self.stiffness
        p = self.preload
        lines = [
            f"no-load backlash {self.backlash * ARCMIN:.4f} arcmin (first contact +{self.first_contact[0] * ARCMIN:.4f} / "
            f"-{self.first_contact[1] * ARCMIN:.4f} arcmin)",
            f"lost motion at ±{self.rating.lost_motion_torque:.4g} N·m: {self.lost_motion * ARCMIN:.4f} arcmin",
            *(f"K1 K2 K3 ({name}): {a:.0f} {b:.0f} {c:.0f} N·m/rad" for name, (a, b, c) in zip("+-", k)),
            f"preload: {len(p.state.engaged)} teeth touching at assembly, interference {p.interference * 1e3:.3f} µm, "
            f"inner-surface von Mises {p.state.inner_max:.0f} MPa, roller loads "
            + ", ".join(f"{r:.1f}" for r in p.state.roller_load) + " N: " + ("within the limits" if p.passes else "; ".join(p.reasons)),
        ]
        return "\n".join(lines)


def _stiffness(twist: dict, d: int, rating: Rating) -> tuple:
    p1, p2, pr = (abs(twist[(d, t)]) for t in (rating.knee_1, rating.knee_2, rating.rated))
    return (rating.knee_1 / p1, (rating.knee_2 - rating.knee_1) / (p2 - p1), (rating.rated - rating.knee_2) / (pr - p2))


def load_curve(design, contact: Contact = Contact(), rating: Rating = Rating(), progress: Callable | None = None) -> LoadCurve:
    """The contact FE of ``design`` from assembly to ±T_R (docs/contact.md §2–3).

    Inputs are checked before any solve (one-line errors); a Newton failure raises
    ``swgjax.fem.ConvergenceError`` with its history. ``progress(str)`` receives status
    lines. Example::

        curve = swgjax.load_curve(swgjax.load_design("examples/profile_optimum.toml"), swgjax.Contact(resolution="coarse"))
        print(curve.summary())
    """
    if not isinstance(rating, Rating):
        raise ValueError(f"rating={rating!r} is invalid: allowed is a swgjax.Rating")
    prob = problem(design, contact)
    prob, free, eq0 = assemble(prob, progress)
    state = measure(prob, eq0)
    depth = float(max(0.0, -min(free.points.c[free.points.candidate], default=0.0)))
    reasons = []
    if state.inner_max > contact.stress_limit:
        reasons.append(f"inner-surface von Mises {state.inner_max:.0f} MPa > stress_limit {contact.stress_limit:g} MPa")
    if len(state.roller_load) and max(abs(state.roller_load)) > contact.bearing_limit:
        reasons.append(f"roller load {max(abs(state.roller_load)):.0f} N > bearing_limit {contact.bearing_limit:g} N")
    preload = Preload(state, depth, not reasons, tuple(reasons))
    branches: list[Branch] = [branch(prob, eq0, d, rating, progress) for d in (1, -1)]
    twist, at = {}, {}
    for br in branches:
        for t in (rating.lost_motion_torque, rating.knee_1, rating.knee_2, rating.rated):
            twist[(br.direction, t)], at[(br.direction, t)] = twist_at(prob, br, br.direction * t, rating)
    lm = twist[(1, rating.lost_motion_torque)] - twist[(-1, rating.lost_motion_torque)]
    return LoadCurve(
        preload,
        tuple(branches),
        (branches[0].first_contact, branches[1].first_contact),
        twist,
        lm,
        tuple(_stiffness(twist, d, rating) for d in (1, -1)),
        rating,
        at,
        prob,
    )
