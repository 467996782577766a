"""``dhm-posture simulate``: run the insert-fitting task state machine of a scenario in MuJoCo (issue 6). Work in progress: being written this session."""

from __future__ import annotations

import argparse

from dhm_posture.errors import DhmPostureError

NAME = "simulate"
HELP = "run the insert-fitting task state machine of a scenario in MuJoCo (issue 6) [in progress]"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("args", nargs="*")


def run(args: argparse.Namespace) -> int:
    raise DhmPostureError("dhm-posture simulate: not available yet (in progress)")
