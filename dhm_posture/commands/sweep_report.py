"""``dhm-posture sweep-report``: write plots and an HTML page of a sweep run (issue 8). Work in progress: being written this session."""

from __future__ import annotations

import argparse

from dhm_posture.errors import DhmPostureError

NAME = "sweep-report"
HELP = "write plots and an HTML page of a sweep run (issue 8) [in progress]"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("args", nargs="*")


def run(args: argparse.Namespace) -> int:
    raise DhmPostureError("dhm-posture sweep-report: not available yet (in progress)")
