"""Per-tooth clearances without the engagement mask, for smooth objectives, in µm.

The objective's terms are one function of a :class:`Teeth`, whichever clearance model
(:class:`swgjax.Analytic` or :class:`swgjax.FE`) computed it: :func:`teeth`.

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


def teeth(design, model, phi=None) -> Teeth:
    """Unmasked per-tooth clearances (µm) of a design validated beforehand, by ``model``.

    At ``phi`` (rad; the analytic model only) or, by default, the model's tooth angles.
    Where engaged they equal ``swgjax.backlash(design, phi, model)``; ``model.masked`` is
    ignored (the extension is always returned). Differentiable for either model (the FE
    by its adjoint; a Newton solve that does not converge raises).
    """
    b = swgjax.backlash(design, phi, dataclasses.replace(model, masked=False), check=False)
    return Teeth(b.phi, b.j_plus * UM, b.j_minus * UM, b.overlap_plus * UM, b.overlap_minus * UM)
