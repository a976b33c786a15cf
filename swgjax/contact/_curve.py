"""The torque–twist curve of the contact FE (docs/contact.md §2–3).

The assembly (ψ = 0, the wave generator's load in two steps, contact active: a preload
where the design interferes), then in each direction d = ±1: the first-contact angle ψ_s
(no load before it; located by the secant method on the smallest clearance of the
d-flanks, to 1e-9 mm), then ``steps`` hub rotations chosen to raise the torque in equal
parts to T_R, each solved from the last. ψ(T) at a given torque is the root of T(ψ) − T
by regula falsi (Illinois) between converged states, to 1e-6·T_R.
"""

from __future__ import annotations

import math
from typing import Callable, NamedTuple

import numpy as np

from ..fem._solve import ConvergenceError
from ._measure import State, measure
from ._newton import Equilibrium, solve
from ._problem import Problem, with_corners
from ._settings import Rating

GAP_TOL = 1e-9
"""mm: the first contact is located to this clearance."""

ARCMIN = 180 * 60 / math.pi
"""arcmin per rad."""


class Branch(NamedTuple):
    """One loading direction: the states from ψ = 0 outwards (ψ·d ascending)."""

    direction: int  # +1 or −1
    first_contact: float  # ψ_s·d ≥ 0, rad (0 with preload on the d-flanks)
    states: tuple  # State, ψ = 0 first
    equilibria: tuple  # the Equilibrium of each state (for further solves)


def _report(progress, message):
    if progress is not None:
        progress(message)


def on_rollers(prob: Problem) -> tuple[Problem, Equilibrium]:
    """(``prob`` with the CS tip corners as candidates, the ring deformed by the wave
    generator alone) at ψ = 0: the generator's load in two steps without the CS, its scale
    s set by the FE's gauge, as in the FE model (the state's points are those of the
    given ``prob``)."""
    n2, P = prob.system.n_dofs, len(prob.points.xi)
    q, nu, s, lam = np.zeros(n2), 0.0, 0.0, np.zeros(P)
    for load in (0.5, 1.0):
        free = solve(prob, 0.0, q, nu, s, lam, scale=None, load=load, contact=False)
        q, nu, s = free.q, free.nu, free.s
    return with_corners(prob, free.u), free


def assemble(prob: Problem, progress: Callable | None = None) -> tuple[Problem, Equilibrium, Equilibrium]:
    """(``prob`` with its corners, the ring on its rollers alone (:func:`on_rollers`), the
    assembled gear) at ψ = 0: the CS put on with s held (contact on: a preload where the
    design interferes)."""
    prob, free = on_rollers(prob)
    eq = solve(prob, 0.0, free.q, free.nu, free.s, np.zeros(len(prob.points.xi)), scale=free.s)
    _report(progress, f"assembly: {int(eq.active.sum())} contact points, {eq.iterations} iterations")
    return prob, free, eq


HALVINGS = 6
"""Times a failed hub-rotation step is halved before the failure is raised."""


def _at(prob: Problem, psi: float, start: Equilibrium) -> Equilibrium:
    """The state at ``psi`` from ``start``; a step that fails is taken in halves."""
    try:
        return solve(prob, psi, start.q, start.nu, start.s, start.lam, scale=start.s)
    except ConvergenceError:
        if abs(psi - start.psi) < abs(start.psi + 1e-7) * 0.5**HALVINGS:
            raise
    middle = _at(prob, (psi + start.psi) / 2, start)
    return _at(prob, psi, middle)


def _side_gap(prob: Problem, eq: Equilibrium, direction: int) -> float:
    """Smallest clearance of the d-flanks in radial overlap, mm (inf if none)."""
    pd = eq.points
    on = (prob.points.side == direction) & pd.candidate
    return float(np.min(pd.c[on], initial=np.inf))


def first_contact(prob: Problem, eq0: Equilibrium, direction: int) -> tuple[float, Equilibrium]:
    """(ψ_s, the state there): the hub rotation (rad, sign d) at which the first d-flank
    closes, by secant steps on its clearance from the unloaded state ``eq0``."""
    g0 = _side_gap(prob, eq0, direction)
    if not math.isfinite(g0):
        raise ValueError(f"no flank of side {direction:+d} is engaged: the gear cannot carry torque that way")
    if g0 <= GAP_TOL:
        return 0.0, eq0
    r = float(np.median(eq0.points.r))
    a, ga, eq = 0.0, g0, eq0
    b = direction * g0 / r
    for _ in range(30):
        eq_b = _at(prob, b, eq)
        gb = _side_gap(prob, eq_b, direction)
        if abs(gb) <= GAP_TOL:
            return b, eq_b
        a, ga, b, eq = b, gb, b - gb * (b - a) / (gb - ga), eq_b
    raise ConvergenceError(f"the first contact of side {direction:+d} was not located in 30 secant steps (clearance {gb:.3e} mm)", eq_b.history)


def branch(prob: Problem, eq0: Equilibrium, direction: int, rating: Rating, progress=None) -> Branch:
    """The states of one direction, from ψ = 0 to beyond T = d·T_R."""
    states, eqs = [measure(prob, eq0)], [eq0]
    psi_s, eq = first_contact(prob, eq0, direction)
    if psi_s != 0.0:
        states.append(measure(prob, eq))
        eqs.append(eq)
    _report(progress, f"direction {direction:+d}: first contact at {psi_s * ARCMIN:+.5f} arcmin")
    steps = prob.contact.steps
    target = rating.rated
    dpsi = direction * target / (prob.k_cup / 1000.0) / steps  # the cup alone: the first step is small
    while direction * states[-1].torque < target:
        eq = _at(prob, eq.psi + dpsi, eq)
        st = measure(prob, eq)
        stiffness = (st.torque - states[-1].torque) / dpsi
        states.append(st)
        eqs.append(eq)
        _report(progress, f"direction {direction:+d}: psi {eq.psi * ARCMIN:+.4f} arcmin, T {st.torque:+.4f} N·m, "
                f"{len(st.engaged)} teeth, {st.iterations} iterations")
        if stiffness > 0:  # ΔT/Δψ: positive both ways
            dpsi = direction * target / steps / abs(stiffness)
        if len(states) > 4 * steps + 4:
            raise ConvergenceError(f"direction {direction:+d}: T_R = {target} N·m not reached in {len(states)} steps", eq.history)
    return Branch(direction, abs(psi_s), tuple(states), tuple(eqs))


def twist_at(prob: Problem, br: Branch, torque: float, rating: Rating) -> tuple[float, State]:
    """(ψ, state) where T(ψ) = ``torque`` (sign of the branch) on ``br``, by Illinois."""
    d = br.direction
    T = np.array([d * s.torque for s in br.states])
    k = int(np.searchsorted(T, d * torque))
    if k == 0 or k >= len(T):
        raise ValueError(f"torque {torque} N·m lies outside the branch's range {T[0] * d:.4g}…{T[-1] * d:.4g} N·m")
    lo, hi = br.equilibria[k - 1], br.equilibria[k]
    f_lo, f_hi = T[k - 1] - d * torque, T[k] - d * torque
    side = 0
    for _ in range(60):
        psi = (lo.psi * f_hi - hi.psi * f_lo) / (f_hi - f_lo)
        eq = _at(prob, psi, lo)
        st = measure(prob, eq)
        f = d * st.torque - d * torque
        if abs(f) <= 1e-6 * rating.rated:
            return psi, st
        if f < 0:
            lo, f_lo = eq, f
            if side == -1:
                f_hi /= 2
            side = -1
        else:
            hi, f_hi = eq, f
            if side == 1:
                f_lo /= 2
            side = 1
    raise ConvergenceError(f"psi at T = {torque} N·m not found in 60 steps", eq.history)
