"""Sub-commands of ``dhm-posture``; each module defines ``NAME``, ``HELP``, ``add_arguments(parser)``
and ``run(args) -> int``. Register a new command by adding its module to ``COMMANDS``."""

from __future__ import annotations

import importlib
from types import ModuleType

#: module names (in ``dhm_posture.commands``) in the order they are listed by ``--help``
COMMANDS: tuple[str, ...] = ("model", "urdf", "solve", "features", "schema", "report", "view", "validate", "simulate", "sweep",
                              "sweep_report")


def load_commands() -> list[ModuleType]:
    """Import every registered command module."""
    return [importlib.import_module(f"dhm_posture.commands.{name}") for name in COMMANDS]
