"""Per-tooth clearances without the engagement mask, for smooth objectives, in µm.

Two sources give the same :class:`Teeth`: the analytic backlash (:func:`teeth`) and the
FE model (:func:`fe_teeth`, :func:`swgjax.fem.backlash`); the objective's terms are one
function of a :class:`Teeth` whichever computed it.

:func:`swgjax.backlash` returns NaN where a flank is out of radial overlap, which is right
for reporting but makes a weighted sum jump when a tooth enters or leaves engagement. An
objective needs the continuous extension (``masked=False``): the same metric on the
collapsed flank window, finite everywhere and equal to the backlash where engaged.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import jax

import swgjax

UM = swgjax.UM


class Teeth(NamedTuple):
    """Per-tooth clearances of one design, in µm; every field has the shape of ``phi``."""

    phi: jax.Array  # undeformed FS tooth axis angle, rad
    j_plus: jax.Array  # clearance of the working flank (facing increasing φ), µm
    j_minus: jax.Array  # clearance of the other flank, µm
    overlap_plus: jax.Array  # signed radial overlap depth of the + flank, µm (engaged iff ≥ 0)
    overlap_minus: jax.Array  # the same for the − flank, µm


def teeth(design, phi, options: swgjax.Options) -> Teeth:
    """Unmasked per-tooth clearances (µm) of a design validated beforehand (``check=False``).

    Where engaged they equal ``swgjax.backlash(design, phi, options)``; ``options.masked``
    is ignored (the extension is always returned).
    """
    options = dataclasses.replace(options, masked=False)
    b = swgjax.backlash(design, phi, options, check=False)
    return Teeth(b.phi, b.j_plus * UM, b.j_minus * UM, b.overlap_plus * UM, b.overlap_minus * UM)


def clearances(design, options: swgjax.Options, fem=None) -> Teeth:
    """The unmasked clearances of ``design`` at ``swgjax.tooth_angles(design)``: analytic
    by ``options`` (:func:`teeth`) or, with ``fem`` (a :class:`swgjax.fem.Options`), of
    the FE model (:func:`fe_teeth`)."""
    return teeth(design, swgjax.tooth_angles(design), options) if fem is None else fe_teeth(design, fem)


def fe_teeth(design, options) -> Teeth:
    """Unmasked per-tooth FE clearances (µm) of ``design`` by ``options``
    (:class:`swgjax.fem.Options`; ``masked`` is ignored, the extension is returned).

    Differentiable by the adjoint of :func:`swgjax.fem.backlash`; a Newton solve that
    does not converge raises (:class:`swgjax.fem.ConvergenceError` from the host).
    """
    b = swgjax.fem.backlash(design, dataclasses.replace(options, masked=False))
    return Teeth(b.phi, b.j_plus * UM, b.j_minus * UM, b.overlap_plus * UM, b.overlap_minus * UM)


def fe_options(options: swgjax.Options, **fields):
    """The :class:`swgjax.fem.Options` of the analytic objective's clearances ``options``:
    the same metric (``tip``, ``min`` or ``softmin``) and softmin temperature, unmasked,
    with ``fields`` (resolution, max_iterations, ...) set."""
    try:
        return swgjax.fem.Options(metric=options.metric, tau=options.tau, masked=False, **fields)
    except ValueError as e:
        raise ValueError(f"[backlash] method={options.method!r} has no FE counterpart ({e})") from None
