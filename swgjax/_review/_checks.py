"""The verdicts of a design review, each a pure function of the design and the settings.

Each returns a :class:`Verdict`: PASS/FAIL (or not judged) with its key figure and the data
behind it. :func:`review` runs them all (docs/review.md).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import NamedTuple

import numpy as np

from .._analytic_model import Analytic
from .._backlash import backlash
from .._geometry import geometry
from .._output_backlash import ARCMIN, SHARING_TRAVEL, output_backlash
from .._profiles import cs_half_angle, fs_half_angle
from .._rim import DEFAULT_STRAIN_LIMIT, max_rim_bending_strain
from .._summary import flank_summary
from ..contact._settings import Contact, Rating
from .._infra._units import DEG, UM, integer, number


@dataclasses.dataclass(frozen=True)
class ReviewSettings:
    """What a review judges and how finely (static, hashable). Lengths in mm.

    Attributes:
        positions: WG positions N per FS pitch of the analytic cycle and the output
            backlash (N ≥ 8 for a verdict).
        fe_offsets: FE solves per FS pitch: the teeth shifted by δ = k·p/N_FE, k < N_FE
            (1: the tooth angles only).
        fe_resolution: the FE mesh (``coarse``, ``default``, ``fine``).
        model: the analytic model of the analytic verdicts (the hard ``min`` metric).
        tolerances: the σ of the as-built verdict (:class:`swgjax.Tolerances`); None: not judged.
        samples, seed: fresh as-built gears and their numpy seed.
        check: the first ``check`` of them are re-run with the global deviations exact, to
            bound the first-order error (:func:`swgjax.as_built_check`).
        p_max: the allowed probability of interference over the full cycle (its 95 %
            Clopper–Pearson upper bound is judged).
        min_land: the smallest tooth thickness and space width allowed along every flank, mm;
            None: 0.1 module.
        strain_limit: the largest rim bending strain allowed.
        load: also run the contact FE from assembly to ±T_R on the ``fe_resolution``
            mesh (:func:`swgjax.load_curve`, about a minute on the coarse mesh).
        rating: the rated and knee torques of the load verdict (:class:`swgjax.Rating`).
    """

    positions: int = 8
    fe_offsets: int = 4
    fe_resolution: str = "default"
    model: Analytic = Analytic("arclength:min", flank_samples=256)
    tolerances: object = None
    samples: int = 100_000
    seed: int = 1
    check: int = 2000
    p_max: float = 0.01
    min_land: float | None = None
    strain_limit: float = DEFAULT_STRAIN_LIMIT
    load: bool = False
    rating: Rating = Rating()

    def __post_init__(self):
        for name in ("positions", "fe_offsets", "samples", "check"):
            integer(name, getattr(self, name))
        integer("seed", self.seed, 0)
        if not number("p_max", self.p_max, low=0.0, low_open=True) < 1:
            raise ValueError(f"p_max={self.p_max!r} is invalid: allowed is 0 < p_max < 1")
        number("strain_limit", self.strain_limit, low=0.0, low_open=True)
        if self.min_land is not None:
            number("min_land", self.min_land, low=0.0, unit="mm")
        if not isinstance(self.model, Analytic):
            raise ValueError(f"model={self.model!r} is invalid: allowed is a swgjax.Analytic (the analytic verdicts)")
        if not isinstance(self.load, bool):
            raise ValueError(f"load={self.load!r} is invalid: allowed is true or false")
        if not isinstance(self.rating, Rating):
            raise ValueError(f"rating={self.rating!r} is invalid: allowed is a swgjax.Rating")

    def quick(self) -> ReviewSettings:
        """A coarse review: 4 positions, 2 FE offsets on the coarse mesh, 64 flank samples,
        2000 as-built gears of which 200 are checked exactly."""
        return dataclasses.replace(
            self,
            positions=4,
            fe_offsets=min(self.fe_offsets, 2),
            fe_resolution="coarse",
            model=dataclasses.replace(self.model, flank_samples=64),
            samples=min(self.samples, 2000),
            check=min(self.check, 200),
        )


class Verdict(NamedTuple):
    """One verdict of a review: ``passed`` (None: not judged), the key figure as text,
    and its numbers (JSON-ready; clearances in µm, angles in degrees)."""

    name: str
    passed: bool | None
    figure: str
    data: dict


def _flanks(b) -> dict:
    """Minimum clearance per flank (µm) and where (deg), interfering and near-contact
    counts, of a per-tooth result (numpy)."""
    out = {}
    for side, j, engaged in (("plus", b.j_plus, b.engaged_plus), ("minus", b.j_minus, b.engaged_minus)):
        s = flank_summary(np.asarray(b.phi), np.asarray(j), np.asarray(engaged))
        out[side] = {
            "min_um": float(s.min) * UM,
            "at_deg": float(s.argmin_phi) * DEG,
            "interfering": int(s.interfering),
            "within_5um": int(s.within_5um),
        }
    return out


def _clearance_figure(f: dict, where: str = "teeth") -> str:
    p, m = f["plus"], f["minus"]
    return (
        f"min j+ {p['min_um']:+.3f} um at {p['at_deg']:.2f} deg, min j- {m['min_um']:+.3f} um at {m['at_deg']:.2f} deg; "
        f"{p['interfering'] + m['interfering']} interfering flanks, {p['within_5um']} {where} with 0 <= j+ <= 5 um"
    )


def _clearance_verdict(name: str, b, where: str = "teeth") -> Verdict:
    f = _flanks(b)
    bad = f["plus"]["interfering"] + f["minus"]["interfering"]
    data = {**f, "phi_deg": (np.asarray(b.phi) * DEG).tolist(), "j_plus_um": _um(b.j_plus, b.engaged_plus), "j_minus_um": _um(b.j_minus, b.engaged_minus)}
    return Verdict(name, bad == 0, _clearance_figure(f, where), data)


def _um(j, engaged) -> list:
    return [float(x) * UM if e else None for x, e in zip(np.asarray(j), np.asarray(engaged))]


def analytic_teeth(design, settings: ReviewSettings) -> Verdict:
    """The analytic model at the tooth angles 0 ≤ φ_k ≤ π/2: no engaged flank interferes."""
    return _clearance_verdict("analytic, tooth angles", backlash(design, model=settings.model))


def cycle_angles(design, positions: int) -> np.ndarray:
    """``positions`` angles per FS pitch over [0, π/2], rad (the tooth angles among them).
    By the double symmetry and the mirror (φ → −φ swaps the flanks) both flanks there cover
    every WG position of the cycle."""
    return np.linspace(0.0, math.pi / 2, positions * (design.z_flex // 4) + 1)


def analytic_cycle(design, settings: ReviewSettings) -> Verdict:
    """The analytic model at every WG position: N per pitch over the quarter."""
    b = backlash(design, cycle_angles(design, settings.positions), settings.model)
    return _clearance_verdict(f"analytic, every WG position ({settings.positions} per pitch)", b, "tooth positions")


def fe_offsets(design, settings: ReviewSettings) -> np.ndarray:
    """The FE's tooth offsets δ_k = k·(2π/z_f)/N_FE, rad."""
    return 2 * math.pi / design.z_flex * np.arange(settings.fe_offsets) / settings.fe_offsets


def manufacturable(design, settings: ReviewSettings) -> Verdict:
    """Tooth thickness and space width of both gears along their whole flanks (tip and
    root included) ≥ ``min_land``, single-valued flanks, rim bending strain ≤ its limit."""
    g = geometry(design, np)
    land = 0.1 * design.module if settings.min_land is None else settings.min_land
    n = 257
    r1 = np.linspace(float(g.rf1), float(g.ra1), n)
    r2 = np.linspace(float(g.ra2), float(g.rf2), n)
    d1 = np.asarray(fs_half_angle(design, g, r1, np))
    e2 = np.asarray(cs_half_angle(design, g, r2, np))
    p1, p2 = 2 * math.pi / design.z_flex, 2 * math.pi / design.z_circular
    lands = {
        "fs_tooth_tip_mm": 2 * r1[-1] * d1[-1],
        "fs_tooth_min_mm": float(np.min(2 * r1 * d1)),
        "fs_space_root_mm": r1[0] * (p1 - 2 * d1[0]),
        "cs_tooth_tip_mm": r2[0] * (p2 - 2 * e2[0]),
        "cs_tooth_min_mm": float(np.min(r2 * (p2 - 2 * e2))),
        "cs_space_root_mm": 2 * r2[-1] * e2[-1],
    }
    height1, height2 = r1 * np.cos(d1), r2 * np.cos(e2)
    slopes = {"fs_flank_slope": float(np.min(np.diff(height1) / np.diff(r1))), "cs_flank_slope": float(np.min(np.diff(height2) / np.diff(r2)))}
    strain = max_rim_bending_strain(design)
    thinnest = min(lands, key=lands.get)
    passed = min(lands.values()) >= land and min(slopes.values()) > 0 and strain <= settings.strain_limit
    figure = (
        f"thinnest {thinnest.removesuffix('_mm').replace('_', ' ')} {lands[thinnest]:.4f} mm (>= {land:.4f} mm); "
        f"flanks single-valued: {'yes' if min(slopes.values()) > 0 else 'NO'}; rim strain {strain:.5f} (<= {settings.strain_limit:g})"
    )
    data = {k: float(v) for k, v in lands.items()} | slopes | {"min_land_mm": land, "rim_strain": float(strain), "strain_limit": settings.strain_limit}
    return Verdict("manufacturable", bool(passed), figure, data)


def fe_model(settings: ReviewSettings):
    """The review's FE: nonlinear, the generator's physical support, ``min`` metric."""
    from ..fem._model import FE

    return FE(metric="min", resolution=settings.fe_resolution)


class Shared:
    """What several verdicts on one design share, each computed once, on first use."""

    def __init__(self, design, settings: ReviewSettings):
        self.design, self.settings = design, settings

    @functools.cached_property
    def solves(self) -> list:
        """The review's FE at every offset δ of :func:`fe_offsets`."""
        from .._corrected import fe_solves

        return fe_solves(self.design, fe_model(self.settings), self.settings.fe_offsets)

    @functools.cached_property
    def model(self):
        """The corrected model: the review's analytic model plus the correction measured
        from :attr:`solves` (:func:`swgjax.corrected`)."""
        from .._corrected import corrected

        s = self.settings
        return corrected(self.design, s.model, fe_model(s), s.fe_offsets, solves=self.solves)

    @functools.cached_property
    def as_built(self):
        """The independent Monte Carlo on :attr:`model` (:func:`swgjax.as_built_check`),
        None without tolerances."""
        from .._as_built._check import as_built_check

        s = self.settings
        if s.tolerances is None:
            return None
        return as_built_check(self.design, s.tolerances, p_max=s.p_max, model=self.model, samples=s.samples, seed=s.seed, check=s.check, positions=s.positions)


def output(design, settings: ReviewSettings, shared: Shared | None = None) -> Verdict:
    """The no-load output backlash B = ψ₊ + ψ₋ over the cycle (arcmin) on the corrected
    model: defined (no flank interferes), its first contacts and sharing teeth; with
    tolerances also B over the as-built gears, to first order: each flank's first contact
    ψ_s scales with its worst clearance over the cycle, ψ_s,gear = ψ_s·W_s,gear/W_s."""
    shared = Shared(design, settings) if shared is None else shared
    o = output_backlash(design, shared.model, positions=settings.positions)
    interference = bool(o.interference_plus) or bool(o.interference_minus)
    phi = np.asarray(o.phi)
    data = {
        "total_arcmin": float(o.total) * ARCMIN,
        "psi_plus_arcmin": float(o.psi_plus) * ARCMIN,
        "psi_minus_arcmin": float(o.psi_minus) * ARCMIN,
        "first_plus_deg": float(phi[int(o.first_plus)]) * DEG,
        "first_minus_deg": float(phi[int(o.first_minus)]) * DEG,
        "sharing_plus": int(o.sharing_plus),
        "sharing_minus": int(o.sharing_minus),
        "interference": interference,
        "residual_mm": float(o.residual),
    }
    if interference:
        return Verdict("output backlash", False, "undefined: a flank interferes at no load (no play, but a fault or a preload)", data)
    figure = (
        f"B = {data['total_arcmin']:.3f} arcmin (psi+ {data['psi_plus_arcmin']:.3f}, psi- {data['psi_minus_arcmin']:.3f}); "
        f"first contact {data['first_plus_deg']:+.2f} / {data['first_minus_deg']:+.2f} deg, "
        f"{data['sharing_plus']} / {data['sharing_minus']} sharing teeth"
    )
    c = shared.as_built
    if c is not None and np.all(c.nominal_flank_worst > 0):
        psi = np.array([float(o.psi_plus), float(o.psi_minus)])
        b = np.sum(psi * c.flank_worst / c.nominal_flank_worst, axis=1) * ARCMIN
        data |= {"as_built_median_arcmin": float(np.median(b)), "as_built_p99_arcmin": float(np.percentile(b, 99))}
        figure += f"; as built: median {data['as_built_median_arcmin']:.3f}, 99th percentile {data['as_built_p99_arcmin']:.3f} arcmin"
    return Verdict("output backlash", True, figure, data)


def sharing(b) -> int:
    """Engaged + flanks whose clearance is within the sharing travel (5 µm, as for the
    output backlash's sharing teeth) of the smallest engaged + clearance."""
    j, engaged = np.asarray(b.j_plus), np.asarray(b.engaged_plus)
    return int(np.sum(engaged & (j <= np.min(j[engaged], initial=np.inf) + SHARING_TRAVEL))) if engaged.any() else 0


def fe(design, settings: ReviewSettings, shared: Shared | None = None) -> Verdict:
    """The nonlinear FE with the generator's physical support (rollers; the whole surface
    for the cam), ``min`` metric, at the tooth angles and at every offset δ of
    :func:`fe_offsets`: no engaged flank interferes at any. Its sharing teeth
    (:func:`sharing`) at δ = 0 are the figure of load sharing."""
    model = fe_model(settings)
    results = (Shared(design, settings) if shared is None else shared).solves
    per_offset = [_flanks(b) for b in results]
    bad = sum(f["plus"]["interfering"] + f["minus"]["interfering"] for f in per_offset)
    worst = min(per_offset, key=lambda f: min(f["plus"]["min_um"], f["minus"]["min_um"]))
    k = per_offset.index(worst)
    at = fe_offsets(design, settings)[k] * DEG
    residual = max(float(np.max(np.asarray(b.residual))) for b in results)
    data = {
        "offsets_deg": (fe_offsets(design, settings) * DEG).tolist(),
        "per_offset": per_offset,
        "interfering": bad,
        "sharing": sharing(results[0]),
        "residual": residual,
        "phi_deg": [(np.asarray(b.phi) * DEG).tolist() for b in results],
        "j_plus_um": [_um(b.j_plus, b.engaged_plus) for b in results],
        "j_minus_um": [_um(b.j_minus, b.engaged_minus) for b in results],
    }
    between = settings.fe_offsets - 1
    name = f"FE, tooth angles and {between} WG position{'s' if between > 1 else ''} between them" if between else "FE, tooth angles"
    figure = (
        f"{bad} interfering flanks over {settings.fe_offsets} WG positions per pitch; worst at offset {at:.3f} deg: "
        + _clearance_figure(worst).split("; ")[0]
        + f"; {data['sharing']} teeth within {SHARING_TRAVEL * UM:g} um of the closest at the tooth angles ({model.resolution} mesh, Newton residual <= {residual:.1e})"
    )
    return Verdict(name, bad == 0, figure, data)


def as_built(design, settings: ReviewSettings, shared: Shared | None = None) -> Verdict:
    """P(interference over the full cycle) of the as-built gears under ``tolerances``,
    by an independent Monte Carlo (:func:`swgjax.as_built_check`) on the corrected model
    (:attr:`Shared.model`: the review's analytic model plus the FE verdict's correction):
    its 95 % Clopper–Pearson upper bound ≤ p_max. Not judged without tolerances."""
    name = "as built, full mesh cycle"
    if settings.tolerances is None:
        return Verdict(name, None, "not judged: no tolerances given ([tolerances] or [robust] of --config)", {})
    c = (Shared(design, settings) if shared is None else shared).as_built
    p = c.probability
    data = {
        "samples": c.samples,
        "interfering": c.interfering,
        "p": c.interfering / c.samples,
        "clopper_pearson_95": [p.low, p.high],
        "p_max": c.p_max,
        "median_worst_um": c.median_worst,
        "quantile_worst_um": c.quantile_worst,
        "linearization_um": c.linearization,
        "worst_um": (c.worst * UM).tolist(),
    }
    figure = (
        f"P = {data['p']:.5f}, 95% Clopper-Pearson [{p.low:.5f}, {p.high:.5f}] (<= {c.p_max:g}) over {c.samples} gears; "
        f"{c.p_max:g}-quantile of the worst clearance {c.quantile_worst:+.3f} um, median {c.median_worst:+.3f} um"
    )
    return Verdict(name, bool(c.passed), figure, data)


def load(design, settings: ReviewSettings) -> Verdict:
    """The contact FE from assembly to ±T_R (:func:`swgjax.load_curve` on the review's FE
    mesh, ``rating``): passes when the preload, if any, is within the limits of
    :class:`swgjax.Contact`. The figure: the lost motion, K_1 each way, the play or zero
    backlash and the preload; the data also K_2, K_3 (docs/contact.md §5)."""
    from ..contact._load import load_curve
    from ..contact._report import verdict

    curve = load_curve(design, Contact(resolution=settings.fe_resolution), settings.rating)
    passed, text = verdict(curve)
    r = settings.rating
    data = {
        "backlash_arcmin": curve.backlash * ARCMIN,
        "first_contact_arcmin": [x * ARCMIN for x in curve.first_contact],
        "lost_motion_arcmin": curve.lost_motion * ARCMIN,
        "lost_motion_torque_Nm": r.lost_motion_torque,
        "stiffness_Nm_per_rad": {"plus": list(curve.stiffness[0]), "minus": list(curve.stiffness[1])},
        "preload_teeth": len(curve.preload.state.engaged),
        "preload_reasons": list(curve.preload.reasons),
        "interference_mm": curve.preload.interference,
    }
    k = curve.stiffness
    figure = (
        f"lost motion {data['lost_motion_arcmin']:.3f} arcmin at ±{r.lost_motion_torque:.3g} N·m, K1 {k[0][0]:.0f}/{k[1][0]:.0f} N·m/rad (+/-); "
        f"{text} ({settings.fe_resolution} mesh)"
    )
    return Verdict("load, assembly to ±T_R", passed, figure, data)
