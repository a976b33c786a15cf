"""The ``swgjax`` command line: ``swgjax COMMAND ...``.

Built-in commands register themselves through :data:`COMMANDS`; other installed packages
(e.g. ``optim``) add commands through the entry-point group ``swgjax.commands``, each an
object ``register(subparsers)``. swgjax itself never imports them by name.

Before any command runs, :func:`main` turns on JAX's persistent compilation cache
(:mod:`swgjax._infra._compile_cache`) unless ``--no-cache`` or ``SWGJAX_CACHE_DIR=off``.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from importlib.metadata import entry_points

from .._infra._compile_cache import ENV_VAR, OFF, enable_compile_cache

COMMANDS = ("swgjax._cli._compare", "swgjax._cli._coning", "swgjax._cli._export", "swgjax._cli._fem", "swgjax._cli._load", "swgjax._cli._sweep", "swgjax._cli._review")
"""Modules whose ``register(subparsers)`` adds a built-in subcommand."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="swgjax",
        description="Backlash of strain wave gears.",
        epilog=(
            "Compiled programs are cached in $XDG_CACHE_HOME/swgjax/jax (~/.cache/swgjax/jax), "
            f"or ${ENV_VAR}; {ENV_VAR}={OFF} or --no-cache turns the cache off."
        ),
    )
    parser.add_argument(
        "--no-cache",
        action="store_true",
        help="do not use the persistent compilation cache (compile everything afresh)",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(name).register(sub)
    for ep in entry_points(group="swgjax.commands"):
        ep.load()(sub)
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if not args.no_cache:
            enable_compile_cache()
        return args.func(args) or 0
    except ValueError as e:
        print(f"swgjax {args.command}: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
