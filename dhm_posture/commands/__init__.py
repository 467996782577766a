"""Sub-commands of ``dhm-posture``; each module defines ``NAME``, ``HELP``, ``add_arguments(parser)``
and ``run(args) -> int``. Register a new command by adding its module to ``COMMANDS``.

A command's name on the command line is its module name with ``_`` as ``-`` (``sweep_report`` ->
``sweep-report``); :func:`load_command` imports that one module only, so that running one command
does not pay for the imports of all the others (``--help`` still loads them all).
"""

from __future__ import annotations

import importlib
from types import ModuleType

#: module names (in ``dhm_posture.commands``) in the order they are listed by ``--help``
COMMANDS: tuple[str, ...] = ("model", "urdf", "solve", "features", "schema", "report", "view", "validate", "simulate", "sweep",
                              "sweep_report", "cache")


def load_commands() -> list[ModuleType]:
    """Import every registered command module."""
    return [importlib.import_module(f"dhm_posture.commands.{name}") for name in COMMANDS]


def load_command(name: str) -> ModuleType | None:
    """The command module whose ``NAME`` is ``name`` (as typed on the command line), importing only
    that module; None when no registered module is named so (or its ``NAME`` differs)."""
    module = name.replace("-", "_")
    if module not in COMMANDS:
        return None
    mod = importlib.import_module(f"dhm_posture.commands.{module}")
    return mod if getattr(mod, "NAME", None) == name else None
