"""Benchmark: load a >= 1 M-triangle workstation mesh and extract its support features.

The workstation is built by script (seeded): a table (subdivided top and four legs), subdivided
boxes and cabinets, and many tessellated rails and bars (grid-meshed cylinders, 48 sections,
near-equilateral triangles) at assorted orientations. It is written as one binary STL (the usual
single-file CAD export: every triangle carries its own vertices, so loading includes merging
vertices), then timed: ``load_mesh`` (read + validate + merge), ``extract_features`` and the sum.
Goal: load + extract <= 10 s. The same parts are also written as a GLB scene of named
objects (one object per part: per-object overhead) and timed load + extract. Peer, in the same run on the same loaded mesh: trimesh's own
coplanar-facet computation ``mesh.facets`` (+ ``facets_boundary``), which finds only exact planar
facets (no bounding polygons, no cylinders).

The script also checks that the extraction found what was built (the top, every rail's radius).

Run: ``.venv/bin/python benchmarks/bench_features.py [--triangles 1000000] [--repeat 3]``
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import trimesh

sys.path.insert(0, str(Path(__file__).parent))
from _common import figure, machine

from dhm_posture.environment.extraction import extract_features
from dhm_posture.environment.meshes import Environment, load_mesh


def grid_cylinder(radius: float, length: float, sections: int = 48) -> trimesh.Trimesh:
    """Closed cylinder along +Z (0..length), side meshed as a grid of near-equilateral triangles."""
    step = 2 * np.pi * radius / sections
    nr = max(1, round(length / step))
    th = np.linspace(0, 2 * np.pi, sections, endpoint=False)
    z = np.linspace(0, length, nr + 1)
    ring = np.column_stack([radius * np.cos(th), radius * np.sin(th)])
    V = np.column_stack([np.tile(ring, (nr + 1, 1)), np.repeat(z, sections)])
    i, j = np.meshgrid(np.arange(nr), np.arange(sections), indexing="ij")
    a = (i * sections + j).ravel()
    b = (i * sections + (j + 1) % sections).ravel()
    F = np.vstack([np.column_stack([a, b, b + sections]), np.column_stack([a, b + sections, a + sections])])
    c0, c1 = len(V), len(V) + 1
    V = np.vstack([V, [[0, 0, 0], [0, 0, length]]])
    jj = np.arange(sections)
    top = nr * sections
    caps = np.vstack([np.column_stack([np.full(sections, c0), (jj + 1) % sections, jj]),
                      np.column_stack([np.full(sections, c1), top + jj, top + (jj + 1) % sections])])
    return trimesh.Trimesh(V, np.vstack([F, caps]), process=False)


def subdivided_box(extents: tuple[float, float, float], center: tuple[float, float, float], levels: int
                   ) -> trimesh.Trimesh:
    """A box with each face subdivided ``levels`` times (12 * 4**levels triangles)."""
    m = trimesh.creation.box(extents)
    for _ in range(levels):
        m = m.subdivide()
    m.apply_translation(center)
    return m


def workstation_parts(target_triangles: int = 1_000_000, seed: int = 0
                      ) -> tuple[list[trimesh.Trimesh], dict[str, object]]:
    """The benchmark workstation's parts (meshes [m]) and what was built into them."""
    rng = np.random.default_rng(seed)
    parts = [subdivided_box((1.6, 0.8, 0.04), (0.9, 0.0, 0.74), 7)]  # table top, 196 608 triangles
    for x in (0.15, 1.65):
        for y in (-0.35, 0.35):
            parts.append(subdivided_box((0.05, 0.05, 0.72), (x, y, 0.36), 5))
    parts += [subdivided_box((0.5, 0.5, 0.45), (-0.5, 0.6, 0.225), 6),  # stool-height box
              subdivided_box((0.6, 0.4, 1.1), (2.3, 0.0, 0.55), 6),  # cabinet
              subdivided_box((0.4, 0.4, 0.2), (0.5, -1.0, 0.1), 6)]  # step
    rails = []
    n = sum(len(p.faces) for p in parts)
    while n < target_triangles:
        r = float(rng.uniform(0.015, 0.04))
        length = float(rng.uniform(0.4, 1.2))
        c = grid_cylinder(r, length)
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        T = trimesh.geometry.align_vectors([0, 0, 1], axis)
        T[:3, 3] = rng.uniform([-1.0, -1.5, 0.2], [3.0, 1.5, 1.8])
        c.apply_transform(T)
        parts.append(c)
        rails.append(r)
        n += len(c.faces)
    return parts, {"rails": rails, "top_area": 1.6 * 0.8}


def workstation(target_triangles: int = 1_000_000, seed: int = 0) -> tuple[trimesh.Trimesh, dict[str, object]]:
    """The benchmark workstation as one mesh [m] and what was built into it."""
    parts, built = workstation_parts(target_triangles, seed)
    return trimesh.util.concatenate(parts), built


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--triangles", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    print("machine:", machine())
    print(f"trimesh {trimesh.__version__}, numpy {np.__version__}")
    parts, built = workstation_parts(args.triangles)
    mesh = trimesh.util.concatenate(parts)
    rails = built["rails"]
    assert isinstance(rails, list)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "workstation.stl"
        mesh.export(path)
        size_mb = path.stat().st_size / 1e6
        print(f"workstation: {len(mesh.faces)} triangles, {len(rails)} rails, binary STL {size_mb:.0f} MB")
        t_load, t_ext, t_peer = [], [], []
        for _ in range(args.repeat):
            t = time.perf_counter()
            objs = load_mesh(path, name="workstation")
            t_load.append(time.perf_counter() - t)
            t = time.perf_counter()
            fs = extract_features(Environment(tuple(objs)))
            t_ext.append(time.perf_counter() - t)
            peer_mesh = trimesh.Trimesh(objs[0].mesh.vertices.copy(), objs[0].mesh.faces.copy(), process=False)
            t = time.perf_counter()
            facets = peer_mesh.facets
            _ = peer_mesh.facets_boundary
            t_peer.append(time.perf_counter() - t)
        # the same workstation as a GLB scene of named parts (one object each)
        scene = trimesh.Scene()
        for i, p in enumerate(parts):
            scene.add_geometry(p, geom_name=f"part{i:03d}", node_name=f"part{i:03d}")
        glb = Path(tmp) / "workstation.glb"
        scene.export(glb)
        t_scene = []
        for _ in range(args.repeat):
            t = time.perf_counter()
            fs_scene = extract_features(Environment(tuple(load_mesh(glb, name="ws"))))
            t_scene.append(time.perf_counter() - t)
    # sanity: the features are the ones built
    top = max((f for f in fs.planes if f.normal[2] > 0.9999), key=lambda f: f.area)
    assert abs(top.area / float(built["top_area"]) - 1) < 1e-6 and abs(top.origin[2] - 0.76) < 1e-6, top
    radii = np.sort([c.radius for c in fs.cylinders])
    assert len(radii) == len(rails) and np.allclose(radii, np.sort(rails), rtol=1e-6), (len(radii), len(rails))

    assert len(fs_scene.cylinders) == len(rails) and len(fs_scene.planes) == len(fs.planes)

    load_s, ext_s, peer_s, scene_s = (float(np.median(x)) for x in (t_load, t_ext, t_peer, t_scene))
    total = load_s + ext_s
    print(f"features: {len(fs.planes)} planes, {len(fs.cylinders)} cylinders; trimesh facets: {len(facets)}")
    print(f"load_mesh (read STL + validate + merge)  {load_s:7.2f} s   (runs: {np.round(t_load, 2).tolist()})")
    print(f"extract_features                         {ext_s:7.2f} s   (runs: {np.round(t_ext, 2).tolist()})")
    print(f"load + extract                           {total:7.2f} s")
    print(f"peer: trimesh mesh.facets + boundary     {peer_s:7.2f} s   (runs: {np.round(t_peer, 2).tolist()})")
    print(f"ratio extract / trimesh facets           {ext_s / peer_s:7.2f}")
    print(f"GLB scene, {len(parts)} named parts: load + extract {scene_s:7.2f} s   "
          f"(runs: {np.round(t_scene, 2).tolist()})")
    figure("features", "load_s", load_s, "s", "", "")
    figure("features", "extract_s", ext_s, "s", "", "trimesh_facets")
    figure("features", "load_plus_extract_s", total, "s", "<= 10", "")
    figure("features", "trimesh_facets_s", peer_s, "s", "", "self")
    figure("features", "ratio_extract_over_trimesh_facets", ext_s / peer_s, "x", "", "trimesh_facets")
    figure("features", "glb_scene_load_plus_extract_s", scene_s, "s", "<= 10", "")


if __name__ == "__main__":
    main()
