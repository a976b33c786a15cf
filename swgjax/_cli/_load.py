"""``swgjax load``: the contact FE from assembly to ±T_R (docs/contact.md §5)."""

from __future__ import annotations

from pathlib import Path

from .._coning import FaceWidth
from .._io import read_toml
from ..contact._settings import Contact, Rating
from ..fem._mesh import LEVELS
from ._common import (
    add_config_argument,
    add_design_argument,
    add_json_argument,
    add_out_argument,
    add_plot_argument,
    add_quiet_argument,
    check_outputs,
    design_from_args,
    input_file,
    Progress,
    Report,
    write_artifacts,
)

ARTIFACTS = {
    "load.json": "the catalogue quantities, the verdict and every state with its per-tooth forces (as --json)",
    "load.png": "the torque-twist curve both ways with the catalogue's three-segment fit (as --plot)",
    "load_share.png": "each tooth's share of the torque at T_LM, T_1, T_2, T_R",
    "load_flanks.png": "the contact pressure along the flanks at +-T_R",
    "load.txt": "the printed report",
}
"""The files of ``--out DIR``."""

FLAGS = {"face_width": ("--face-width", "width"), "contact": ("--resolution", "resolution"), "rating": ("--rated-torque", "rated")}
"""{config table: (the flag that overrides one of its keys, that key)}."""


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "load",
        help="the gear under load: preload, torque-twist curve to +-T_R, lost motion, K1-K3 (contact FE)",
        description=(
            "Turns the FS output against the held WG and CS from assembly to the rated torque both ways by the contact FE "
            "(docs/contact.md): prints the play, the lost motion, the stiffness K1-K3 per direction and the preload's verdict, "
            "the states of each direction and each tooth's share of the torque at T_LM, T_1, T_2 and T_R. "
            "About a minute on the coarse mesh (2 cores), several on the default mesh."
        ),
    )
    add_design_argument(p)
    add_config_argument(p, what="config whose [contact], [rating] and [face_width] tables set the contact FE, the torques and the face width (docs/contact.md §5)")
    p.add_argument("--resolution", metavar="LEVEL", help=f"FE mesh: {', '.join(LEVELS)} (default {Contact.resolution}; overrides [contact])")
    p.add_argument("--rated-torque", type=float, metavar="NM", help=f"rated torque T_R, N·m (default {Rating.rated:g}; overrides [rating]); the knees must stay below it, T_1 < T_2 < T_R")
    p.add_argument("--face-width", type=float, metavar="MM", help=f"face width b of the teeth, mm (default {FaceWidth.width:g}; overrides [face_width])")
    add_json_argument(p, "the catalogue quantities and every state")
    add_plot_argument(p, "the torque-twist curve")
    add_out_argument(p, ARTIFACTS)
    add_quiet_argument(p)
    p.set_defaults(func=run)


def settings_from_args(args) -> tuple[Contact, Rating]:
    """The :class:`Contact` and :class:`Rating` of ``--config``'s tables, overridden by the
    flags given; an error names the table or flag it comes from."""
    cfg = read_toml(input_file(args.config, "--config")) if args.config else {}
    tables, where = {}, {}
    for name, (flag, key) in FLAGS.items():
        if not isinstance(cfg.get(name, {}), dict):
            raise ValueError(f"{args.config}: [{name}] must be a table")
        table = dict(cfg.get(name, {}))
        sources = [f"{args.config}: [{name}]"] if name in cfg else []
        value = getattr(args, flag[2:].replace("-", "_"))
        if value is not None:
            table[key] = value
            sources.append(flag)
        tables[name], where[name] = table, " with ".join(sources) or f"[{name}]"
    face = FaceWidth.from_table(tables["face_width"], where["face_width"])
    return Contact.from_dict(tables["contact"], where["contact"], face), Rating.from_dict(tables["rating"], where["rating"])


def run(args) -> int:
    check_outputs(args)
    contact, rating = settings_from_args(args)
    design = design_from_args(args)
    progress = Progress("load", args.quiet)
    from ..contact._load import load_curve  # the FE loads here, after every argument was checked
    from ..contact._report import format_curve, load_payload

    with progress.step(f"contact FE on the {contact.resolution if isinstance(contact.resolution, str) else 'custom'} mesh"):
        curve = load_curve(design, contact, rating, progress)
    report = Report()
    report(format_curve(Path(args.design).name if args.design else "seed design", curve))

    def figures():
        from ..contact._figures import load_figures

        return load_figures(curve)

    write_artifacts(args, "load", report, lambda: load_payload(design, curve), figures)
    return 0
