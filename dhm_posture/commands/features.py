"""``dhm-posture features``: load workstation meshes and list their support features.

Prints one row per feature (kind, name, normal or axis, area or radius and length), or the
:meth:`FeatureSet.to_dict` JSON with ``--json``. ``--near X Y Z --max-distance D`` keeps the
features within D [m] of the world point (X, Y, Z) [m] (the F^p, F^c short-list of sec. 3.2.3).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from dhm_posture.environment.extraction import extract_features
from dhm_posture.environment.features import FeatureSet
from dhm_posture.environment.meshes import Environment, MeshError, load_mesh

NAME = "features"
HELP = "list the planar and cylindrical support features of workstation meshes"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("mesh", nargs="+", type=Path, metavar="MESH",
                   help="mesh file(s): STL, OBJ, PLY, OFF, GLB/glTF (STEP with the 'step' extra)")
    p.add_argument("--units", choices=("m", "mm", "in"), default="m", help="length unit of the files (default m)")
    p.add_argument("--up", choices=("Z", "Y"), default="Z", help="up axis of the files (default Z)")
    p.add_argument("--json", action="store_true", help="print the features as JSON")
    p.add_argument("--near", type=float, nargs=3, metavar=("X", "Y", "Z"),
                   help="keep features near this world point [m] (needs --max-distance)")
    p.add_argument("--max-distance", type=float, metavar="D", help="distance limit for --near [m]")
    p.add_argument("--angle-tol-deg", type=float, default=1.0, help="plane angle tolerance [deg] (default 1)")
    p.add_argument("--distance-tol", type=float, default=0.002, help="plane/cylinder fit tolerance [m] (default 0.002)")
    p.add_argument("--min-plane-area", type=float, default=0.005, help="smallest plane reported [m^2] (default 0.005)")


def _format_table(fs: FeatureSet) -> str:
    rows = [("kind", "name", "normal / axis", "area [m^2] / radius x length [m]")]
    for f in fs.planes:
        n = f.normal
        rows.append(("plane", f.name, f"({n[0]:+.3f}, {n[1]:+.3f}, {n[2]:+.3f})",
                     f"{f.area:.4f}" + (f"  ({len(f.holes)} holes)" if f.holes else "")))
    for c in fs.cylinders:
        a = c.axis
        rows.append(("cylinder", c.name, f"({a[0]:+.3f}, {a[1]:+.3f}, {a[2]:+.3f})",
                     f"r {c.radius:.4f} x {c.length:.3f}"))
    widths = [max(len(r[k]) for r in rows) for k in range(4)]
    lines = ["  ".join(cell.ljust(w) for cell, w in zip(r, widths, strict=True)).rstrip() for r in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    lines.append(f"{len(fs.planes)} planes, {len(fs.cylinders)} cylinders")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    if (args.near is None) != (args.max_distance is None):
        raise MeshError("--near X Y Z and --max-distance D go together; give both or neither",
                        field="--max-distance")
    if args.max_distance is not None and not args.max_distance >= 0:
        raise MeshError(f"must be >= 0 [m], got {args.max_distance}", field="--max-distance")
    objs = []
    for path in args.mesh:
        objs.extend(load_mesh(path, units=args.units, up=args.up))
    fs = extract_features(Environment(tuple(objs)), angle_tol_deg=args.angle_tol_deg,
                          distance_tol=args.distance_tol, min_plane_area=args.min_plane_area)
    if args.near is not None:
        fs = fs.near(args.near, args.max_distance)
    print(json.dumps(fs.to_dict(), indent=1) if args.json else _format_table(fs))
    return 0
