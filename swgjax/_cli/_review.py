"""``swgjax review``: every verdict on one design, with an exit code that says whether all passed.

The optional ``--config`` is a review config, or a study config of ``swgjax optimize``
(docs/review.md): the review reads its ``[review]`` table, the tolerances of
``[tolerances]`` or of ``[robust]`` (its sigma keys and ``p_max``), and ignores the study's
own tables.
"""

from __future__ import annotations

import dataclasses

from ._common import (
    add_config_argument,
    add_json_argument,
    add_out_argument,
    add_plot_argument,
    add_quiet_argument,
    check_outputs,
    input_file,
    Progress,
    Report,
    write_artifacts,
)
from .._io import load_design, read_toml
from .._design import seed_design
from .._infra._units import known_keys
from .._review._checks import ReviewSettings
from ..contact._settings import Rating

ARTIFACTS = {
    "review.json": "every verdict with its numbers (as --json)",
    "review.png": "the review at a glance (as --plot)",
    "review.txt": "the printed verdicts",
}
"""The files of ``--out DIR``."""

REVIEW_KEYS = ("positions", "fe_offsets", "fe_resolution", "method", "flank_samples", "samples", "seed", "check", "p_max", "min_land", "strain_limit", "load")
"""The keys of a ``[review]`` table."""
STUDY_TABLES = ("variables", "model", "objective", "optimizer", "fe_stage")
"""Tables of a study config that the review does not read."""
ROBUST_SETTINGS = ("samples", "seed", "width", "positions", "verify_samples", "verify_seed", "verify_positions")
"""Keys of a study's ``[robust]`` table that set its optimizer, not the tolerances."""


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "review",
        help="every verdict on one design: analytic, FE, as built, manufacturable, output backlash",
        description=(
            "Judges the design of --design (default: the seed) by every model: the analytic model at the tooth "
            "angles and over the cycle, the nonlinear FE at the tooth angles and between them, the as-built "
            "gears under the tolerances of --config, manufacturability, the no-load output backlash "
            "and, with --load, the gear under load by the contact FE (docs/review.md). Exit 0 if every judged verdict passes, 1 if one fails."
        ),
    )
    p.add_argument("--design", metavar="FILE.toml", help="design file (default: the seed design)")
    add_config_argument(p, what="review or study config: [review], [tolerances] or [robust], [rating] (docs/review.md)")
    p.add_argument("--quick", action="store_true", help="a coarse review: 4 WG positions per pitch, 2 FE offsets on the coarse mesh, 2000 as-built gears (200 checked exactly)")
    p.add_argument("--load", action="store_true", help="also run the contact FE from assembly to +-T_R on the review's FE mesh (about a minute coarse; [review] load = true)")
    add_json_argument(p, "every verdict with its numbers")
    add_plot_argument(p, "the review at a glance")
    add_out_argument(p, ARTIFACTS)
    add_quiet_argument(p)
    p.set_defaults(func=run)


def settings_from_config(cfg: dict, where: str) -> ReviewSettings:
    """The :class:`ReviewSettings` of a review or study config (module docstring)."""
    from .._analytic_model import Analytic
    from .._as_built._tolerance import Tolerances

    tables = ("review", "tolerances", "robust", "rating", *STUDY_TABLES)
    known_keys(cfg, tables, where, noun="table")
    if "tolerances" in cfg and "robust" in cfg:
        raise ValueError(f"{where}: the tolerances are given twice, by [tolerances] and by [robust]: give one")
    values = dict(cfg.get("review", {}))
    known_keys(values, REVIEW_KEYS, f"{where}: [review]")
    model = {k: values.pop(k) for k in ("method", "flank_samples") if k in values}
    kwargs = {}
    if model:
        kwargs["model"] = Analytic(**{"method": ReviewSettings().model.method, "flank_samples": ReviewSettings().model.flank_samples, **model})
    sigmas = dict(cfg.get("tolerances", {}))
    if "robust" in cfg:
        robust = {k: v for k, v in cfg["robust"].items() if k not in ROBUST_SETTINGS}
        if "p_max" in robust and "p_max" not in values:
            values["p_max"] = robust["p_max"]
        sigmas = {k: v for k, v in robust.items() if k != "p_max"}
    if "rating" in cfg:
        kwargs["rating"] = Rating.from_dict(cfg["rating"], f"{where}: [rating]")
    if sigmas:
        kwargs["tolerances"] = Tolerances.from_table(sigmas, f"{where}: [{'robust' if 'robust' in cfg else 'tolerances'}]")
    return ReviewSettings(**values, **kwargs)


def _figure(result):
    from .._review._figure import review_figure  # matplotlib only when a plot is asked for

    return review_figure(result)


def run(args) -> int:
    check_outputs(args)
    design = load_design(input_file(args.design, "--design")) if args.design else seed_design()
    settings = ReviewSettings()
    if args.config:
        path = input_file(args.config, "--config")
        settings = settings_from_config(read_toml(path), str(path))
    if args.quick:
        settings = settings.quick()
    if args.load:
        settings = dataclasses.replace(settings, load=True)
    progress = Progress("review", args.quiet)
    from .._review._review import review  # the models load here, after every argument was checked

    result = review(design, settings, progress)
    from .._review._report import format_review, review_payload

    report = Report()
    report(format_review(result))
    write_artifacts(args, "review", report, lambda: review_payload(result), lambda: {"review": _figure(result)})
    return 0 if result.passed else 1
