"""``dhm-posture sweep``: run a parametric what-if sweep (issue 8). Work in progress: being written this session."""

from __future__ import annotations

import argparse

from dhm_posture.errors import DhmPostureError

NAME = "sweep"
HELP = "run a parametric what-if sweep (issue 8) [in progress]"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("args", nargs="*")


def run(args: argparse.Namespace) -> int:
    raise DhmPostureError("dhm-posture sweep: not available yet (in progress)")
