"""Command line: ``dhm-posture <command> ...``.

Commands:
    model   build manikins and print/write their description (the demo until the solver exists)
    urdf    write the URDF of a manikin
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from dhm_posture.errors import DhmPostureError
from dhm_posture.model.human import HumanModel
from dhm_posture.model.report import format_summary, model_summary
from dhm_posture.model.urdf import to_urdf

__all__ = ["build_parser", "main"]


def _add_manikin_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--sex", choices=["male", "female"], action="append",
                   help="sex (repeatable; default: one male and one female manikin)")
    p.add_argument("--percentile", type=float, default=50.0, help="ANSUR II stature percentile (default 50)")
    p.add_argument("--stature", type=float, help="stature [m] (with --mass, instead of --percentile)")
    p.add_argument("--mass", type=float, help="body mass [kg] (with --stature)")


def _manikins(args: argparse.Namespace) -> list[HumanModel]:
    sexes = args.sex or ["male", "female"]
    if (args.stature is None) != (args.mass is None):
        raise DhmPostureError("give both --stature [m] and --mass [kg], or neither (then --percentile is used)")
    if args.stature is not None:
        return [HumanModel.from_stature_mass(s, args.stature, args.mass) for s in sexes]
    return [HumanModel.from_percentile(s, args.percentile) for s in sexes]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``dhm-posture``."""
    parser = argparse.ArgumentParser(prog="dhm-posture", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    pm = sub.add_parser("model", help="build manikins; print the segment/joint table and key figures")
    _add_manikin_args(pm)
    pm.add_argument("--out", type=Path, help="write the manikins as JSON to this file")
    pu = sub.add_parser("urdf", help="write the URDF of a manikin")
    _add_manikin_args(pu)
    pu.add_argument("--root", default="pelvis", help="segment used as the URDF root link")
    pu.add_argument("--out", type=Path, required=True, help="URDF file to write")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the process exit status (non-zero only for errors)."""
    args = build_parser().parse_args(argv)
    try:
        models = _manikins(args)
        if args.command == "model":
            for m in models:
                print(format_summary(m))
                print()
            if args.out:
                args.out.parent.mkdir(parents=True, exist_ok=True)
                tmp = args.out.with_suffix(args.out.suffix + ".tmp")
                tmp.write_text(json.dumps([model_summary(m) for m in models], indent=1))
                tmp.replace(args.out)
                print(f"wrote {args.out}")
        elif args.command == "urdf":
            if len(models) != 1:
                raise DhmPostureError("urdf exports one manikin: give exactly one --sex")
            args.out.parent.mkdir(parents=True, exist_ok=True)
            args.out.write_text(to_urdf(models[0], root=args.root))
            print(f"wrote {args.out}")
    except DhmPostureError as exc:
        print(f"dhm-posture: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
