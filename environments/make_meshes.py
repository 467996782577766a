"""Write the workstation meshes of the shipped scenarios into ``environments/meshes/``.

Run ``python environments/make_meshes.py`` to regenerate them; the output is deterministic (no
random numbers, fixed tessellation). Every mesh is written in the world frame of its scenario
(Z up, X forward of the manikin, its right side -Y, metres) except ``c_chair.glb``, which is
written in millimetres with +Y up like a CAD/glTF export, to exercise the ``units``/``up``
options; its scenario loads it with ``units: mm, up: Y``.

Dimensions are chosen for the 50th-percentile male manikin standing with its soles at
x = 0.065 m, y = -/+0.087 m (toes at x = 0.195 m), pelvis at z = 0.937 m, shoulders at
z = 1.457 m. The numbers each scenario file repeats (target positions) are the constants below.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import trimesh

OUT = Path(__file__).resolve().parent / "meshes"


def box(lo: tuple[float, float, float], hi: tuple[float, float, float]) -> trimesh.Trimesh:
    """Axis-aligned box between corners ``lo`` and ``hi`` [m]."""
    lo_a, hi_a = np.asarray(lo, float), np.asarray(hi, float)
    return trimesh.creation.box(extents=hi_a - lo_a,
                                transform=trimesh.transformations.translation_matrix((lo_a + hi_a) / 2))


def table(x: tuple[float, float], y: tuple[float, float], top_z: float, *, top_thickness: float = 0.04,
          leg: float = 0.05) -> trimesh.Trimesh:
    """A table: a top slab whose upper face is at ``top_z`` and four square legs [m]."""
    parts = [box((x[0], y[0], top_z - top_thickness), (x[1], y[1], top_z))]
    for xi in (x[0], x[1] - leg):
        for yi in (y[0], y[1] - leg):
            parts.append(box((xi, yi, 0.0), (xi + leg, yi + leg, top_z - top_thickness)))
    return trimesh.util.concatenate(parts)


def prism_y(profile_xz: list[tuple[float, float]], y: tuple[float, float]) -> trimesh.Trimesh:
    """A prism of a convex, counter-clockwise (x, z) profile extruded along world Y from ``y[0]`` to ``y[1]`` [m]."""
    pts = np.asarray(profile_xz, dtype=float)
    fan = np.array([(0, i, i + 1) for i in range(1, len(pts) - 1)])  # convex: a fan triangulates it
    m = trimesh.creation.extrude_triangulation(pts, fan, height=y[1] - y[0])
    # extrusion is along local +z with the profile in local (x, y); +90 deg about X sends local
    # y -> world z and local z -> world -y, so shift by y[1] to span [y[0], y[1]]
    m.apply_transform(trimesh.transformations.rotation_matrix(math.pi / 2, (1, 0, 0)))
    m.apply_translation((0.0, y[1], 0.0))
    return m


def bar_y(center: tuple[float, float, float], radius: float, length: float, sections: int = 32) -> trimesh.Trimesh:
    """A tessellated cylinder of ``radius`` with its axis along world Y, centred at ``center`` [m]."""
    m = trimesh.creation.cylinder(radius=radius, height=length, sections=sections)
    m.apply_transform(trimesh.transformations.rotation_matrix(-math.pi / 2, (1, 0, 0)))  # z -> y
    m.apply_translation(center)
    return m


def scene(parts: dict[str, trimesh.Trimesh]) -> trimesh.Scene:
    """A scene of named objects (node name = geometry name), in the given order."""
    s = trimesh.Scene()
    for name, m in parts.items():
        s.add_geometry(m, node_name=name, geom_name=name)
    return s


# ----------------------------------------------------------------------------- (a) Fig. 9
#: box on the floor between the manikin and the table: near edge 0.25 m in front of the toes
A_BOX = ((0.445, -0.30, 0.0), (0.845, 0.20, 0.35))        # 0.40 x 0.50 x 0.35 m
A_TABLE = {"x": (0.87, 1.47), "y": (-0.60, 0.60), "top_z": 0.75}
#: object to reach (right palm, palm down): 0.975 m in front of the pelvis, 0.03 m above the table
A_TARGET = (0.97, -0.10, 0.78)

# ----------------------------------------------------------------------------- (b) Fig. 11
B_FRONT_X = 0.45          # manikin-side face of the front panel [m]
B_WORKTOP_Z = 0.80        # work surface inside the enclosure [m]
B_LIP_Z = 0.95            # top edge of the front panel (below the opening) [m]
B_TARGET = (1.00, -0.15, 0.83)
B_DEPTH = 0.70            # front face to back face [m]


def workstation_b() -> trimesh.Scene:
    x0, t = B_FRONT_X, 0.02
    x1 = x0 + B_DEPTH
    return scene({
        "panel_front": box((x0, -0.50, 0.0), (x0 + t, 0.50, B_LIP_Z)),
        "worktop": box((x0 + t, -0.48, B_WORKTOP_Z - 0.04), (x1 - t, 0.48, B_WORKTOP_Z)),
        "panel_left": box((x0, 0.48, 0.0), (x1, 0.50, 1.60)),
        "panel_right": box((x0, -0.50, 0.0), (x1, -0.48, 1.60)),
        "panel_back": box((x1 - t, -0.48, 0.0), (x1, 0.48, 1.60)),
    })


# ----------------------------------------------------------------------------- (c) Fig. 12a
C_SEAT = {"x": (-0.62, -0.17), "y": (-0.225, 0.225), "top_z": 0.45}
C_ARMREST_TOP_Z = 0.67
C_TARGET = (-0.40, 0.0, 0.45)   # pelvis_seat on the seat


def chair_c() -> trimesh.Scene:
    (x0, x1), (y0, y1), zs = C_SEAT["x"], C_SEAT["y"], C_SEAT["top_z"]
    legs = [box((xi, yi, 0.0), (xi + 0.04, yi + 0.04, zs - 0.04))
            for xi in (x0, x1 - 0.04) for yi in (y0 - 0.06, y1 + 0.02)]
    return scene({
        "seat": box((x0, y0, zs - 0.04), (x1, y1, zs)),
        "backrest": box((x0 - 0.03, y0, zs), (x0, y1, zs + 0.50)),
        "armrest_left": box((x0, y1 + 0.02, C_ARMREST_TOP_Z - 0.04), (x1, y1 + 0.08, C_ARMREST_TOP_Z)),
        "armrest_right": box((x0, y0 - 0.08, C_ARMREST_TOP_Z - 0.04), (x1, y0 - 0.02, C_ARMREST_TOP_Z)),
        "armrest_posts": trimesh.util.concatenate(
            [box((x1 - 0.04, yi, zs - 0.04), (x1, yi + 0.04, C_ARMREST_TOP_Z - 0.04))
             for yi in (y0 - 0.07, y1 + 0.03)]),
        "legs": trimesh.util.concatenate(legs),
    })


def to_mm_y_up(s: trimesh.Scene) -> trimesh.Scene:
    """The scene as a CAD tool would export it: millimetres, +Y up (inverse of ``units: mm, up: Y``)."""
    # the loader maps file (x, y, z) -> world (x, -z, y); its inverse is world (x, y, z) -> file (x, z, -y)
    R = np.array([[1, 0, 0, 0], [0, 0, 1, 0], [0, -1, 0, 0], [0, 0, 0, 1]], dtype=float)
    T = R @ np.diag([1000.0, 1000.0, 1000.0, 1.0])
    out = trimesh.Scene()
    for name in s.graph.nodes_geometry:
        m = s.geometry[name].copy()
        m.apply_transform(T)
        out.add_geometry(m, node_name=name, geom_name=name)
    return out


# ----------------------------------------------------------------------------- (d) Fig. 12b
D_BOX = ((-0.62, -0.225, 0.0), (-0.17, 0.225, 0.45))      # box seat, 0.45 m high
D_BAR = {"center": (0.30, 0.0, 0.80), "radius": 0.02, "length": 0.80}
D_TARGET = (-0.40, 0.0, 0.45)


# ----------------------------------------------------------------------------- (e) insert fitting
E_TABLE = {"x": (0.30, 0.90), "y": (-0.60, 0.60)}
E_INSERT = {"x0": 0.35, "depth": 0.05, "width": 0.03, "pitch": 0.10, "row_center_y": -0.10, "count": 10}


def elbow_height_m() -> float:
    """Standing elbow-joint height of the 50th-percentile male manikin [m] (neutral posture)."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from dhm_posture.model.human import HumanModel

    m = HumanModel.from_percentile("male", 50)
    return float(m.segment_poses(np.zeros(m.n_dof))["r_forearm"][2, 3])


def insert_y(i: int) -> float:
    """Centre y of insert support ``i`` (1..10; 1 is the leftmost, +y) [m]."""
    e = E_INSERT
    return e["row_center_y"] + e["pitch"] * ((e["count"] + 1) / 2 - i)


def inserts_e(top_z: float) -> trimesh.Scene:
    """Ten wedge-shaped insert supports whose 45-degree faces look up and back at the manikin."""
    e = E_INSERT
    x0, d = e["x0"], e["depth"]
    profile = [(x0, top_z), (x0 + d, top_z), (x0 + d, top_z + d)]    # hypotenuse: the 45-deg face
    return scene({f"insert_{i:02d}": prism_y(profile, (insert_y(i) - e["width"] / 2, insert_y(i) + e["width"] / 2))
                  for i in range(1, e["count"] + 1)})


def insert_face_point(i: int, top_z: float) -> tuple[float, float, float]:
    """Centre of the 45-degree face of insert ``i`` [m]."""
    e = E_INSERT
    return (e["x0"] + e["depth"] / 2, insert_y(i), top_z + e["depth"] / 2)


# ----------------------------------------------------------------------------- (f) polishing board
F_BOARD = (0.40, 0.30, 0.02)    # length (x), width (y), thickness [m], centred at the origin


def write_all(out: Path = OUT) -> dict[str, Path]:
    """Write every mesh; returns file name -> path."""
    out.mkdir(parents=True, exist_ok=True)
    files: dict[str, Path] = {}

    def put(name: str, data: bytes | str) -> None:
        p = out / name
        p.write_bytes(data if isinstance(data, bytes) else data.encode())
        files[name] = p

    put("a_box.stl", box(*A_BOX).export(file_type="stl"))
    put("a_table.obj", trimesh.exchange.obj.export_obj(table(A_TABLE["x"], A_TABLE["y"], A_TABLE["top_z"]),
                                                      include_normals=False, include_texture=False))
    put("b_workstation.glb", workstation_b().export(file_type="glb"))
    put("c_chair.glb", to_mm_y_up(chair_c()).export(file_type="glb"))
    put("d_box_seat.stl", box(*D_BOX).export(file_type="stl"))
    put("d_bar.ply", bar_y(D_BAR["center"], D_BAR["radius"], D_BAR["length"]).export(file_type="ply"))
    cx = D_BAR["center"][0]
    posts = trimesh.util.concatenate([box((cx - 0.02, yc - 0.02, 0.0), (cx + 0.02, yc + 0.02, D_BAR["center"][2]))
                                      for yc in (-0.44, 0.44)])
    put("d_bar_posts.off", trimesh.exchange.off.export_off(posts))
    top = 0.9 * elbow_height_m()
    put("e_table.stl", table(E_TABLE["x"], E_TABLE["y"], top).export(file_type="stl"))
    put("e_inserts.glb", inserts_e(top).export(file_type="glb"))
    put("f_board.stl", box(tuple(-0.5 * v for v in F_BOARD), tuple(0.5 * v for v in F_BOARD)).export(file_type="stl"))
    return files


def main() -> None:
    files = write_all()
    total = sum(p.stat().st_size for p in files.values())
    for name, p in files.items():
        print(f"{p.stat().st_size:8d}  {name}")
    print(f"{total:8d}  bytes in {OUT}")
    top = 0.9 * elbow_height_m()
    print(f"(e) elbow height {elbow_height_m():.4f} m -> table top {top:.4f} m; 45-deg face centres:")
    for i in range(1, E_INSERT["count"] + 1):
        print(f"    insert_{i:02d}: " + ", ".join(f"{v:.4f}" for v in insert_face_point(i, top)))


if __name__ == "__main__":
    main()
