"""Command line: ``dhm-posture <command> ...`` (commands live in :mod:`dhm_posture.commands`).

Errors of the project (bad input, bad files) print one line and exit with status 2; an
infeasible task is a normal result and exits with 0.
"""

from __future__ import annotations

import argparse
import sys

from dhm_posture.commands import load_commands
from dhm_posture.errors import DhmPostureError

__all__ = ["build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``dhm-posture``."""
    parser = argparse.ArgumentParser(prog="dhm-posture", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for mod in load_commands():
        p = sub.add_parser(mod.NAME, help=mod.HELP, description=mod.__doc__)
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the process exit status (non-zero only for errors)."""
    args = build_parser().parse_args(argv)
    try:
        return int(args._run(args))
    except DhmPostureError as exc:
        print(f"dhm-posture: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
