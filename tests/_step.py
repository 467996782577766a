"""A minimal STEP (ISO 10303-21, AP214) writer for test files: an axis-aligned box as a manifold
solid B-rep (planes, lines, edge loops). Test-only helper; no CAD kernel is needed to write it."""

from __future__ import annotations

from pathlib import Path

import numpy as np

# faces of the box as corner loops, counter-clockwise seen from outside
_FACES = ((0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7))


def step_box(lo: tuple[float, float, float], hi: tuple[float, float, float], path: Path,
             unit: str | None = "MILLI") -> None:
    """Write the box between corners ``lo`` and ``hi`` to ``path``.

    Coordinates are in the file's length unit: ``unit`` is the SI prefix of the metre
    (``"MILLI"``, ``"CENTI"``) or ``None`` for metres.
    """
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    pts = np.array([(x0, y0, z0), (x1, y0, z0), (x1, y1, z0), (x0, y1, z0),
                    (x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1)], dtype=float)
    lines: list[str] = []

    def ent(text: str) -> int:
        lines.append(f"#{len(lines) + 1}={text};")
        return len(lines)

    def vec(v: np.ndarray) -> str:
        return "(" + ",".join(f"{float(c):.6f}" for c in v) + ")"

    cp = [ent(f"CARTESIAN_POINT('',{vec(p)})") for p in pts]
    vp = [ent(f"VERTEX_POINT('',#{c})") for c in cp]
    edges: dict[tuple[int, int], int] = {}

    def edge(a: int, b: int) -> tuple[int, bool]:
        i, j = min(a, b), max(a, b)
        if (i, j) not in edges:
            d = pts[j] - pts[i]
            length = float(np.linalg.norm(d))
            direction = ent(f"DIRECTION('',{vec(d / length)})")
            v = ent(f"VECTOR('',#{direction},{length:.6f})")
            line = ent(f"LINE('',#{cp[i]},#{v})")
            edges[(i, j)] = ent(f"EDGE_CURVE('',#{vp[i]},#{vp[j]},#{line},.T.)")
        return edges[(i, j)], a < b

    faces = []
    for f in _FACES:
        oriented = []
        for k in range(4):
            ec, same = edge(f[k], f[(k + 1) % 4])
            oriented.append(ent(f"ORIENTED_EDGE('',*,*,#{ec},{'.T.' if same else '.F.'})"))
        loop = ent("EDGE_LOOP('',(" + ",".join(f"#{o}" for o in oriented) + "))")
        bound = ent(f"FACE_OUTER_BOUND('',#{loop},.T.)")
        p0, p1, p3 = pts[f[0]], pts[f[1]], pts[f[3]]
        normal = np.cross(p1 - p0, p3 - p0)
        origin = ent(f"CARTESIAN_POINT('',{vec(p0)})")
        dz = ent(f"DIRECTION('',{vec(normal / np.linalg.norm(normal))})")
        dx = ent(f"DIRECTION('',{vec((p1 - p0) / np.linalg.norm(p1 - p0))})")
        placement = ent(f"AXIS2_PLACEMENT_3D('',#{origin},#{dz},#{dx})")
        plane = ent(f"PLANE('',#{placement})")
        faces.append(ent(f"ADVANCED_FACE('',(#{bound}),#{plane},.T.)"))
    shell = ent("CLOSED_SHELL('',(" + ",".join(f"#{x}" for x in faces) + "))")
    brep = ent(f"MANIFOLD_SOLID_BREP('box',#{shell})")
    prefix = f".{unit}." if unit else "$"
    lu = ent(f"(LENGTH_UNIT()NAMED_UNIT(*)SI_UNIT({prefix},.METRE.))")
    au = ent("(NAMED_UNIT(*)PLANE_ANGLE_UNIT()SI_UNIT($,.RADIAN.))")
    su = ent("(NAMED_UNIT(*)SI_UNIT($,.STERADIAN.)SOLID_ANGLE_UNIT())")
    unc = ent(f"UNCERTAINTY_MEASURE_WITH_UNIT(LENGTH_MEASURE(1.E-07),#{lu},'distance_accuracy_value','')")
    ctx = ent(f"(GEOMETRIC_REPRESENTATION_CONTEXT(3)GLOBAL_UNCERTAINTY_ASSIGNED_CONTEXT((#{unc}))"
              f"GLOBAL_UNIT_ASSIGNED_CONTEXT((#{lu},#{au},#{su}))REPRESENTATION_CONTEXT('',''))")
    zero = ent("CARTESIAN_POINT('',(0.,0.,0.))")
    axis = ent(f"AXIS2_PLACEMENT_3D('',#{zero},$,$)")
    app = ent("APPLICATION_CONTEXT('automotive design')")
    ent(f"APPLICATION_PROTOCOL_DEFINITION('international standard','automotive_design',2000,#{app})")
    pc = ent(f"PRODUCT_CONTEXT('',#{app},'mechanical')")
    prod = ent(f"PRODUCT('box','box','',(#{pc}))")
    pdf = ent(f"PRODUCT_DEFINITION_FORMATION('','',#{prod})")
    pdc = ent(f"PRODUCT_DEFINITION_CONTEXT('part definition',#{app},'design')")
    pd = ent(f"PRODUCT_DEFINITION('design','',#{pdf},#{pdc})")
    pds = ent(f"PRODUCT_DEFINITION_SHAPE('','',#{pd})")
    rep = ent(f"ADVANCED_BREP_SHAPE_REPRESENTATION('',(#{axis},#{brep}),#{ctx})")
    ent(f"SHAPE_DEFINITION_REPRESENTATION(#{pds},#{rep})")
    header = ("ISO-10303-21;\nHEADER;\nFILE_DESCRIPTION(('box'),'2;1');\n"
              "FILE_NAME('box.step','2026-12-14T00:00:00',(''),(''),'','','');\n"
              "FILE_SCHEMA(('AUTOMOTIVE_DESIGN { 1 0 10303 214 1 1 1 1 }'));\nENDSEC;\nDATA;\n")
    Path(path).write_text(header + "\n".join(lines) + "\nENDSEC;\nEND-ISO-10303-21;\n")
