"""Helpers of the command-line tests: one-line errors, --help parsing, "no computation"."""

import re

import pytest

from swgjax._cli import build_parser, main


PATH_ERRORS = [
    (["--design", "missing.toml"], "--design missing.toml: no such file"),
    (["--design", "."], "--design .: is a directory"),
    (["--json", "no/such/dir/f.json"], "the folder no/such/dir does not exist"),
    (["--json", "."], "--json .: is a directory"),
]
"""(arguments, phrase of the error) of the path errors every command checks first (run in tmp_path)."""


def one_line_error(capsys, argv) -> str:
    """Run ``argv``; assert exit 2 with one line ``swgjax CMD: error: ...``; return it."""
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err, err
    assert err.startswith(f"swgjax {argv[0]}: error: "), err
    return err


def parser_error(capsys, argv) -> str:
    """Run ``argv``; assert that argparse refuses it (exit 2); return its error line."""
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    return capsys.readouterr().err.strip().splitlines()[-1]


def boom(*args, **kwargs):
    raise AssertionError("computation started before the paths were checked")


def option_help(command: str, capsys) -> tuple[str, dict[str, str]]:
    """The ``--help`` text of ``command`` and {first option string: its help text}."""
    with pytest.raises(SystemExit):
        main([command, "--help"])
    text = capsys.readouterr().out
    entries, current = {}, None
    for line in text.splitlines():
        if re.match(r"^  -", line):
            invocation, *rest = re.split(r"\s{2,}", line.strip(), maxsplit=1)
            current = invocation.split()[0].rstrip(",")
            entries[current] = " ".join(rest)
        elif current and re.match(r"^\s{3,}\S", line):
            entries[current] = (entries[current] + " " + line.strip()).strip()
        else:
            current = None
    return text, entries


def visible_options(command: str) -> list[str]:
    """The first option string of every option of ``command`` shown in --help."""
    sub = next(a for a in build_parser()._actions if hasattr(a, "choices") and isinstance(a.choices, dict))
    return [a.option_strings[0] for a in sub.choices[command]._actions if a.option_strings and a.help != "==SUPPRESS=="]
