"""The viser app: alternative postures in a workstation, with a panel of numbers and what-if controls.

One :class:`PostureViewer` owns one viser server (no global state). The scene and the GUI are the
server's, so every browser tab connected to it sees the same selection and controls. Solving
(the initial solve of a scenario file and every what-if re-solve) runs in a background thread;
the last result stays on screen until the new one arrives. A dynamic-validation time series
(``dhm-posture validate --series``) of the selected alternative is played back with a time
slider and a *Play* box.

Scene tree (node names, all world frame [m]):

- ``/env/<object>``: workstation meshes; ``/features/<feature>``: support feature outlines
  (hidden until the *features* layer is switched on).
- ``/manikin/capsule/<segment>``: one capsule per segment (its pose is the segment's pose);
  ``/manikin/skeleton``: lines between the joint centres; ``/manikin/joint/<joint>``: spheres
  coloured by effort level (or compressive-force level), LOW / MEDIUM / HIGH.
- ``/task/target``, ``/task/force``: task target and task force arrow (force on the environment).
- ``/contacts/<k>/arrow``, ``/contacts/<k>/label``, ``/contacts/<k>/region``: support reaction
  force on the body (``ARROW_M_PER_N`` scale) with its value, and the supporting feature's outline.
- ``/ground/arrow``, ``/ground/zmp``, ``/ground/bos``, ``/ground/fsr``: ground reaction at the ZMP,
  the ZMP, the base of support and the functional stability region.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Self

import numpy as np
import trimesh

from dhm_posture.assess import assess_posture, compressive_forces
from dhm_posture.assess._common import level_color
from dhm_posture.assess._loads import model_for
from dhm_posture.environment.alternatives import Alternative, PostureSet, find_postures
from dhm_posture.environment.collision import Capsule, body_capsules
from dhm_posture.environment.extraction import extract_features
from dhm_posture.environment.features import FeatureSet
from dhm_posture.environment.meshes import Environment
from dhm_posture.errors import DhmPostureError
from dhm_posture.frames import tangent_basis
from dhm_posture.model.human import HumanModel
from dhm_posture.solve.result import PostureResult
from dhm_posture.viewer._data import ValidationSeries, ViewerError, WhatIf, alternative_label, apply_what_if
from dhm_posture.viewer._geometry import arrow_mesh, capsule_mesh_local, closed_polyline, rotation_to_wxyz
from dhm_posture.viewer._server import ResultsPreview, open_server

if TYPE_CHECKING:   # scenario files (pydantic, yaml) load only when a scenario is opened
    from dhm_posture.scenario import BuiltScenario

__all__ = ["ARROW_M_PER_N", "PostureViewer", "SolveFunction"]

#: length of a force arrow per newton [m/N] (400 N -> 0.4 m)
ARROW_M_PER_N = 1.0e-3
#: layers that the panel can switch on and off, with their default visibility
LAYERS: dict[str, bool] = {"environment": True, "features": False, "manikin": True, "skeleton": True,
                           "joints": True, "task": True, "contacts": True, "ground": True}
_GREY = (150, 150, 150)
_BODY = (222, 184, 150)

#: ``solve(built, progress) -> PostureSet``; ``progress(step, done, total)`` as for find_postures
SolveFunction = Callable[["BuiltScenario", Callable[[str, int, int], None]], PostureSet]


def _hex_rgb(h: str) -> tuple[int, int, int]:
    h = h.lstrip("#")
    return (int(h[0:2], 16), int(h[2:4], 16), int(h[4:6], 16))


def _fmt(v: Any, scale: float = 1.0, digits: int = 3) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{float(v) * scale:.{digits}f}"


def _default_solve(built: BuiltScenario, progress: Callable[[str, int, int], None],
                   features: FeatureSet | None = None) -> PostureSet:
    return find_postures(built.model, built.task, built.environment, stance=built.stance, options=built.options,
                         selection=built.selection, features=features, progress=progress)


class PostureViewer:
    """Browser viewer of alternative postures (viser).

    Args:
        alternatives: the postures to show (e.g. ``PostureSet.alternatives`` or
            :func:`~dhm_posture.viewer.load_results`); empty with ``scenario`` given: the scenario
            is solved in the background when the viewer starts.
        scenario: the built scenario (meshes, task, solver inputs); without it there are no meshes
            and no what-if controls.
        model: the manikin (default: the scenario's, else rebuilt from the first result).
        output_dir: folder that the export buttons write to.
        solve: replaces the solver (``solve(built, progress) -> PostureSet``), e.g. in tests.
        environment_map: image-based lighting (nicer on a GPU; slow in software WebGL).
        validation: per alternative id, the figures of ``dhm-posture validate`` (shown in the table).
        series: per alternative id, its validation time series (played back with the time slider).

    Raises:
        ViewerError: neither alternatives nor a scenario.
    """

    def __init__(self, alternatives: Sequence[Alternative] = (), *, scenario: BuiltScenario | None = None,
                 model: HumanModel | None = None, output_dir: str | Path = "viewer_output",
                 solve: SolveFunction | None = None, environment_map: bool = False,
                 validation: dict[str, dict[str, Any]] | None = None,
                 series: dict[str, ValidationSeries] | None = None) -> None:
        if not alternatives and scenario is None:
            raise ViewerError("nothing to show: give alternatives (a results folder) or a scenario")
        self.scenario = scenario
        self.output_dir = Path(output_dir)
        self.environment_map = bool(environment_map)
        self._alternatives: list[Alternative] = list(alternatives)
        self._model = model or (scenario.model if scenario is not None else None)
        self._solve = solve
        self._features: FeatureSet | None = None
        self._what_if: WhatIf | None = WhatIf.of(scenario) if scenario is not None else None
        self._model_cache: dict[tuple[str, float], HumanModel] = {}
        self._assess_cache: dict[tuple[int, str], dict[str, Any]] = {}
        self._selected: str | None = None
        self._colour_by = "effort"
        self._layers = dict(LAYERS)
        self._server: Any = None
        self._nodes: dict[str, Any] = {}
        self._capsules: tuple[Capsule, ...] = ()
        self._capsule_model: HumanModel | None = None
        self._lock = threading.RLock()
        self._wake = threading.Condition(self._lock)
        self._pending: WhatIf | None = None
        self._solving = False
        self._solve_count = 0
        self._stop = False
        self._worker: threading.Thread | None = None
        self._status = ""
        self._gui: dict[str, Any] = {}
        self.last_solve_time_s = float("nan")
        self._validation = dict(validation or {})
        self._series = dict(series or {})
        self._player: threading.Thread | None = None
        self._time_s = float("nan")

    # ------------------------------------------------------------------ public state
    @property
    def alternatives(self) -> list[Alternative]:
        """The alternatives shown (a copy of the list)."""
        with self._lock:
            return list(self._alternatives)

    @property
    def selected(self) -> str | None:
        """The id of the selected alternative."""
        return self._selected

    @property
    def solving(self) -> bool:
        """A solve is running or queued."""
        with self._lock:
            return self._solving or self._pending is not None

    @property
    def solve_count(self) -> int:
        """Finished solves (initial and what-if)."""
        return self._solve_count

    @property
    def status(self) -> str:
        """The status line shown in the panel."""
        return self._status

    @property
    def server(self) -> Any:
        """The viser server (None before :meth:`start`)."""
        return self._server

    @property
    def port(self) -> int:
        """The port served."""
        if self._server is None:
            raise ViewerError("the viewer is not started; call start(port) first")
        return int(self._server.get_port())

    def node_names(self) -> list[str]:
        """Names of the scene nodes the viewer has added (sorted)."""
        with self._lock:
            return sorted(self._nodes)

    def node_poses(self) -> dict[str, tuple[tuple[float, ...], tuple[float, ...]]]:
        """Per node, its (position, wxyz) on the server side."""
        with self._lock:
            return {k: (tuple(float(x) for x in h.position), tuple(float(x) for x in h.wxyz))
                    for k, h in self._nodes.items()}

    def node(self, name: str) -> Any:
        """The viser handle of a node added by the viewer."""
        return self._nodes[name]

    # ------------------------------------------------------------------ lifecycle
    def start(self, port: int = 8080, *, host: str = "127.0.0.1") -> PostureViewer:
        """Serve on ``host:port`` and build the scene and the panel.

        Raises:
            ViewerError: the port is busy or invalid, or the viewer is already started.
        """
        if self._server is not None:
            raise ViewerError("the viewer is already started; stop() it first")
        return self.attach(open_server(port, host, environment_map=self.environment_map))

    def attach(self, server: Any, preview: ResultsPreview | None = None) -> PostureViewer:
        """Build the scene and the panel on an already started viser ``server`` (see
        :func:`~dhm_posture.viewer._server.open_server`); the viewer owns it from now on and
        stops it in :meth:`stop`. With ``preview`` (shown on ``server`` while the viewer loaded),
        its status line and dropdown are taken over, and an alternative picked in the meantime
        stays selected.

        Raises:
            ViewerError: the viewer is already started.
        """
        if self._server is not None:
            raise ViewerError("the viewer is already started; stop() it first")
        self._server = server
        self._stop = False
        picked = None
        if preview is not None and preview.dropdown is not None:
            self._gui["status"], self._gui["dropdown"] = preview.status, preview.dropdown
            picked = str(preview.dropdown.value).split(":", 1)[0]
        self._build_gui()
        self._build_static_scene()
        if self._alternatives:
            ids = {a.id for a in self._alternatives}
            self.select(picked if picked in ids else self._pick_default())
        if preview is not None and preview.status is not None:
            self._set_status("")
        self._worker = threading.Thread(target=self._work, name="dhm-posture-viewer-solver", daemon=True)
        self._worker.start()
        if not self._alternatives and self.scenario is not None:
            self.request_what_if(self._what_if or WhatIf.of(self.scenario))
        return self

    def stop(self) -> None:
        """Stop the server and the solver thread (a running solve finishes in the background)."""
        with self._lock:
            self._stop = True
            self._pending = None
            self._wake.notify_all()
        if self._server is not None:
            self._server.stop()
            self._server = None
        for th in (self._worker, self._player):
            if th is not None:
                th.join(timeout=0.5)
        self._worker = self._player = None
        self._nodes.clear()
        self._gui.clear()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # ------------------------------------------------------------------ selection
    def _pick_default(self) -> str:
        feas = sorted((a for a in self._alternatives if a.result.feasible and a.rank >= 0), key=lambda a: a.rank)
        return (feas[0] if feas else self._alternatives[0]).id

    def select(self, alt_id: str) -> None:
        """Show the alternative ``alt_id``.

        Raises:
            ViewerError: no alternative of that id.
        """
        with self._lock:
            alt = next((a for a in self._alternatives if a.id == alt_id), None)
            if alt is None:
                raise ViewerError(f"no alternative {alt_id!r}; alternatives are "
                                  f"{', '.join(a.id for a in self._alternatives)}")
            self._selected = alt_id
            if self._server is not None:
                with self._server.atomic():
                    self._show_posture(alt)
                dd = self._gui.get("dropdown")
                label = alternative_label(alt)
                if dd is not None and dd.value != label:
                    dd.value = label
                self._update_table(alt)
                self._update_playback_gui()

    def set_colour_by(self, mode: str) -> None:
        """Colour the joint spheres by ``"effort"`` or ``"compressive"`` level."""
        if mode not in ("effort", "compressive"):
            raise ViewerError(f"colour mode {mode!r} must be 'effort' or 'compressive'")
        self._colour_by = mode
        if self._selected is not None:
            self.select(self._selected)

    def set_layer(self, layer: str, visible: bool) -> None:
        """Show or hide a layer (see ``LAYERS``)."""
        if layer not in self._layers:
            raise ViewerError(f"unknown layer {layer!r}; layers are {', '.join(self._layers)}")
        self._layers[layer] = bool(visible)
        prefix = {"environment": "/env/", "features": "/features/", "manikin": "/manikin/capsule/",
                  "skeleton": "/manikin/skeleton", "joints": "/manikin/joint/", "task": "/task/",
                  "contacts": "/contacts/", "ground": "/ground/"}[layer]
        with self._lock:
            for k, h in self._nodes.items():
                if k.startswith(prefix):
                    h.visible = bool(visible)

    def series_ids(self) -> list[str]:
        """Ids of the alternatives with a validation time series."""
        return [k for k in self._series if any(a.id == k for a in self._alternatives)]

    def show_time(self, time_s: float, alt_id: str | None = None) -> dict[str, np.ndarray]:
        """Pose the manikin capsules at ``time_s`` of the validation time series of the selected
        (or ``alt_id``) alternative; returns the segment poses (4x4, world).

        The series holds joint angles only: the root segment of the static posture (the standing
        foot, or the pelvis when seated) keeps its static pose, which is what the hold controller
        aims at; the drift of the root in the simulation is not shown.

        Raises:
            ViewerError: the alternative has no time series.
        """
        alt_id = alt_id or self._selected
        ser = self._series.get(alt_id or "")
        alt = next((a for a in self._alternatives if a.id == alt_id), None)
        if ser is None or alt is None:
            raise ViewerError(f"alternative {alt_id!r} has no validation time series; write one with "
                              f"'dhm-posture validate RESULTS_DIR --series'")
        model = self._model_for(alt.result)
        k = ser.index_at(time_s)
        q = dict(alt.result.joint_angles)
        q.update(zip(ser.dof_names, map(float, ser.joint_angles[k]), strict=True))
        root = alt.result.root or "pelvis"
        T_root = np.asarray(alt.result.segment_frames[root], float)
        frames = model.segment_poses(np.array([q[n] for n in model.dof_names]), root=root, T_root=T_root)
        if self._server is not None:
            with self._lock:
                self._capsules_for(model)
                for c in self._capsules:
                    h = self._nodes[f"/manikin/capsule/{c.segment}"]
                    T = np.asarray(frames[c.segment], float)
                    h.position = T[:3, 3]
                    h.wxyz = rotation_to_wxyz(T[:3, :3])
        self._time_s = float(ser.t[k])
        return {n: np.asarray(T, float) for n, T in frames.items()}

    def _build_playback_gui(self) -> None:
        gui, g = self._server.gui, self._gui
        g["playback"] = folder = gui.add_folder("Playback (validation)", expand_by_default=True)
        with folder:
            g["p_time"] = sl = gui.add_slider("Time [s]", 0.0, 1.0, 0.01, 0.0)
            g["p_play"] = play = gui.add_checkbox("Play", False)

        @sl.on_update
        def _(_: Any) -> None:
            if self._selected in self._series:
                self.show_time(float(sl.value))

        @play.on_update
        def _(_: Any) -> None:
            if play.value and (self._player is None or not self._player.is_alive()):
                self._player = threading.Thread(target=self._play, name="dhm-posture-viewer-playback", daemon=True)
                self._player.start()

        self._update_playback_gui()

    def _update_playback_gui(self) -> None:
        folder = self._gui.get("playback")
        if folder is None:
            return
        ser = self._series.get(self._selected or "")
        folder.visible = ser is not None
        if ser is not None:
            sl = self._gui["p_time"]
            sl.max = float(ser.t[-1])
            sl.step = float(max(np.median(np.diff(ser.t)) if len(ser.t) > 1 else 0.01, 1e-3))
            sl.value = float(ser.t[0])

    def _play(self) -> None:
        """Advance the time slider in real time while *Play* is checked (wrapping at the end)."""
        t_wall = time.perf_counter()
        while not self._stop:
            play, sl = self._gui.get("p_play"), self._gui.get("p_time")
            ser = self._series.get(self._selected or "")
            if play is None or sl is None or not play.value or ser is None:
                return
            now = time.perf_counter()
            t = float(sl.value) + (now - t_wall)
            t_wall = now
            sl.value = float(ser.t[0]) if t > float(ser.t[-1]) else t
            time.sleep(1.0 / 30.0)

    # ------------------------------------------------------------------ what-if
    @property
    def what_if(self) -> WhatIf | None:
        """The what-if parameters of the alternatives shown (None without a scenario)."""
        return self._what_if

    def request_what_if(self, w: WhatIf) -> None:
        """Re-solve the scenario with ``w`` in the background; only the latest request is kept.

        Raises:
            ViewerError: no scenario (a results folder without ``--scenario``).
        """
        if self.scenario is None:
            raise ViewerError("what-if needs the scenario: open a scenario file or pass --scenario")
        if not isinstance(w, WhatIf):
            raise ViewerError(f"what-if parameters must be a WhatIf, got {type(w).__name__}")
        with self._lock:
            self._pending = w
            self._wake.notify_all()
        self._set_status("solving… (queued)")

    def wait_idle(self, timeout: float = 60.0) -> bool:
        """Block until no solve is running or queued; False on timeout."""
        end = time.monotonic() + timeout
        with self._lock:
            while self._solving or self._pending is not None:
                left = end - time.monotonic()
                if left <= 0:
                    return False
                self._wake.wait(min(left, 0.1))
        return True

    def _work(self) -> None:
        while True:
            with self._lock:
                while self._pending is None and not self._stop:
                    self._wake.wait(0.5)
                if self._stop:
                    return
                w, self._pending = self._pending, None
                self._solving = True
            try:
                self._run_solve(w)
            except Exception as exc:  # noqa: BLE001 -- the thread must live on; shown in the panel
                self._set_status(f"solve failed: {exc}")
            finally:
                with self._lock:
                    self._solving = False
                    self._wake.notify_all()

    def _run_solve(self, w: WhatIf) -> None:
        assert self.scenario is not None
        built = apply_what_if(self.scenario, w, model_cache=self._model_cache)
        t0 = time.perf_counter()

        def progress(step: str, done: int, total: int) -> None:
            self._set_status(f"solving… {step} {done}/{total}")

        self._set_status("solving…")
        if self._solve is not None:
            postures = self._solve(built, progress)
        else:
            if self._features is None:
                self._features = extract_features(built.environment)
            postures = _default_solve(built, progress, self._features)
        dt = time.perf_counter() - t0
        with self._lock:
            if self._stop:
                return
            self.last_solve_time_s = dt
            self._alternatives = list(postures.alternatives)
            self._what_if = w
            self._model = built.model
            self._assess_cache.clear()
            self._validation, self._series = {}, {}
            self._solve_count += 1
            if self._server is not None:
                self._refresh_dropdown()
                self.select(self._pick_default())
        n = len(postures.alternatives)
        self._set_status(f"solved in {dt:.1f} s: {n} posture{'s' if n != 1 else ''} ({postures.status})"
                         + (f"; {postures.reason}" if postures.reason else ""))

    # ------------------------------------------------------------------ GUI
    def _set_status(self, text: str) -> None:
        self._status = text
        h = self._gui.get("status")
        if h is not None:
            h.content = f"**{text}**" if text else ""

    def _labels(self) -> list[str]:
        return [alternative_label(a) for a in self._alternatives] or ["(solving…)"]

    def _refresh_dropdown(self) -> None:
        dd = self._gui.get("dropdown")
        if dd is None:
            return
        labels = self._labels()
        dd.options = labels
        if dd.value not in labels:
            dd.value = labels[0]

    def _build_gui(self) -> None:
        gui = self._server.gui
        g = self._gui
        if "status" not in g:
            g["status"] = gui.add_markdown("")
        if "dropdown" in g:   # taken over from the quick-start preview
            dd = g["dropdown"]
            self._refresh_dropdown()
        else:
            g["dropdown"] = dd = gui.add_dropdown("Alternative", self._labels())

        @dd.on_update
        def _(_: Any) -> None:
            pid = str(dd.value).split(":", 1)[0]
            if pid != self._selected and any(a.id == pid for a in self._alternatives):
                self.select(pid)

        g["table"] = gui.add_markdown("")
        with gui.add_folder("Layers", expand_by_default=False):
            for name, on in self._layers.items():
                cb = gui.add_checkbox(name, on)

                def _toggle(_: Any, name: str = name, cb: Any = cb) -> None:
                    self.set_layer(name, bool(cb.value))

                cb.on_update(_toggle)
                g[f"layer:{name}"] = cb
            g["colour"] = col = gui.add_dropdown("Joint colour", ["effort", "compressive"],
                                                 initial_value=self._colour_by)
            col.on_update(lambda _: self.set_colour_by(str(col.value)))
        self._build_playback_gui()
        if self.scenario is not None and self._what_if is not None:
            self._build_what_if_gui()
        with gui.add_folder("Export", expand_by_default=False):
            g["export_glb"] = b1 = gui.add_button("Export GLB (manikin + environment)")
            g["export_json"] = b2 = gui.add_button("Export posture JSON")
            b1.on_click(lambda ev: self._export(ev, "glb"))
            b2.on_click(lambda ev: self._export(ev, "json"))

    def _build_what_if_gui(self) -> None:
        gui, g, w = self._server.gui, self._gui, self._what_if
        assert w is not None
        with gui.add_folder("What if", expand_by_default=True):
            g["w_percentile"] = gui.add_slider("Stature percentile", 1.0, 99.0, 1.0, float(w.percentile))
            g["w_sex"] = gui.add_dropdown("Sex", ["male", "female"], initial_value=w.sex)
            g["w_offset"] = gui.add_vector3("Target offset [m]", (0.0, 0.0, 0.0), step=0.01)
            g["w_force"] = gui.add_number("Force [N]", float(w.force_N), min=0.0, max=1000.0, step=5.0)
            g["w_direction"] = gui.add_vector3("Force direction", w.force_direction, step=0.1)
            g["w_mu"] = gui.add_slider("Friction μ", 0.0, 1.5, 0.05, float(w.mu))
        for k in ("w_percentile", "w_sex", "w_offset", "w_force", "w_direction", "w_mu"):
            g[k].on_update(lambda _: self._what_if_from_gui())

    def _what_if_from_gui(self) -> None:
        g = self._gui
        try:
            w = WhatIf(percentile=float(g["w_percentile"].value), sex=str(g["w_sex"].value),
                       target_offset=tuple(float(x) for x in g["w_offset"].value),  # type: ignore[arg-type]
                       force_N=float(g["w_force"].value),
                       force_direction=tuple(float(x) for x in g["w_direction"].value),  # type: ignore[arg-type]
                       mu=float(g["w_mu"].value))
        except ViewerError as exc:
            self._set_status(str(exc))
            return
        self.request_what_if(w)

    def _update_table(self, alt: Alternative) -> None:
        h = self._gui.get("table")
        if h is not None:
            h.content = self.table_markdown(alt.id)

    def assessment(self, alt_id: str) -> dict[str, Any]:
        """:func:`~dhm_posture.assess.assess_posture` of an alternative (cached)."""
        alt = next(a for a in self._alternatives if a.id == alt_id)
        key = (id(alt.result), alt_id)
        if key not in self._assess_cache:
            try:
                self._assess_cache[key] = assess_posture(alt.result, model=self._model_for(alt.result))
            except DhmPostureError:  # an infeasible result with nulls: show what the result itself holds
                self._assess_cache[key] = {}
        return self._assess_cache[key]

    def table_markdown(self, alt_id: str) -> str:
        """The panel's table of one alternative: λ_overall, ZMP margin, SRFs, RULA / REBA, swivel angles."""
        alt = next((a for a in self._alternatives if a.id == alt_id), None)
        if alt is None:
            raise ViewerError(f"no alternative {alt_id!r}")
        r, a = alt.result, self.assessment(alt_id)
        rows = [("status", r.status + (f" ({r.reason_code})" if r.reason_code else "")),
                ("supports", ", ".join(alt.supports) or "none"),
                ("λ_overall", _fmt(r.lambda_overall)),
                ("ZMP margin [mm]", _fmt(r.fsr_margin_m, 1000.0, 1))]
        for c in r.contacts:
            rows.append((f"SRF {c.site} [N]", (f"{np.linalg.norm(c.force):.0f} (normal {c.normal_force:.0f}, "
                                               f"β {c.friction_angle_deg:.0f}°)")))
        if r.ground_reaction_force:
            rows.append(("ground reaction [N]", f"{np.linalg.norm(r.ground_reaction_force):.0f}"))
        for side in ("r", "l"):
            ru = (a.get("rula") or {}).get(side)
            rb = (a.get("reba") or {}).get(side)
            if ru or rb:
                rows.append((f"RULA / REBA ({side})", f"{ru['grand'] if ru else '-'} / {_reba(rb)}"))
        for side, sw in (a.get("swivel") or {}).items():
            rows.append((f"swivel angle ({side}) [°]", _fmt(sw.get("angle_deg"), 1.0, 1)))
        v = self._validation.get(alt.id) or getattr(r, "validation", None)
        if v:
            rows.append(("validation", f"{v.get('verdict', '-')}" + (f" ({v['reason']})" if v.get("reason") else "")))
        if r.reason:
            rows.append(("reason", r.reason))
        body = "\n".join(f"| {k} | {v} |" for k, v in rows)
        return f"| {alt.id} | |\n|---|---|\n{body}"

    # ------------------------------------------------------------------ scene
    def _model_for(self, result: PostureResult) -> HumanModel:
        if self._model is not None and set(result.joint_angles) <= set(self._model.dof_names) and \
                (not result.manikin or abs(float(result.manikin.get("stature_m", 0)) -
                                           float(self._model.anthropometry.stature)) < 1e-6):
            return self._model
        return model_for(result)

    def _add(self, name: str, handle: Any) -> Any:
        old = self._nodes.pop(name, None)
        if old is not None and old is not handle:
            old.remove()
        self._nodes[name] = handle
        layer = _layer_of(name)
        if layer is not None and not self._layers[layer]:
            handle.visible = False
        return handle

    def _remove_prefix(self, prefix: str) -> None:
        for k in [k for k in self._nodes if k.startswith(prefix)]:
            self._nodes.pop(k).remove()

    def _build_static_scene(self) -> None:
        sc = self._server.scene
        sc.add_grid("/grid", width=4.0, height=4.0, cell_size=0.1, position=(0.5, 0.0, 0.0))
        if self.scenario is None:
            return
        env: Environment = self.scenario.environment
        for o in env.objects:
            m = o.mesh
            self._add(f"/env/{o.name}", sc.add_mesh_simple(
                f"/env/{o.name}", np.asarray(m.vertices, np.float32), np.asarray(m.faces, np.uint32),
                color=(170, 180, 200), opacity=0.8, flat_shading=True, side="double", cast_shadow=False,
                receive_shadow=False))
        if self._features is None:
            self._features = extract_features(env)
        for f in (*self._features.planes, *self._features.cylinders):
            pts = np.asarray(f.boundary_world(), float)
            if len(pts) < 2:
                continue
            segs = closed_polyline(pts) if f.kind == "plane" else np.stack([pts[:-1], pts[1:]], axis=1)
            name = f"/features/{f.name.replace('/', '_')}"
            self._add(name, sc.add_line_segments(name, segs, (255, 140, 0), thickness=0.004))

    def _capsules_for(self, model: HumanModel) -> None:
        if self._capsule_model is model and self._capsules:
            return
        sc = self._server.scene
        self._remove_prefix("/manikin/capsule/")
        self._capsules = body_capsules(model)
        self._capsule_model = model
        for c in self._capsules:
            mesh = capsule_mesh_local(c.p0_local, c.p1_local, c.radius)
            name = f"/manikin/capsule/{c.segment}"
            self._add(name, sc.add_mesh_simple(name, np.asarray(mesh.vertices, np.float32),
                                               np.asarray(mesh.faces, np.uint32), color=_BODY, opacity=0.6,
                                               cast_shadow=False, receive_shadow=False))

    def _show_posture(self, alt: Alternative) -> None:
        sc = self._server.scene
        r = alt.result
        model = self._model_for(r)
        self._capsules_for(model)
        frames = {k: np.asarray(v, float) for k, v in r.segment_frames.items()}
        for c in self._capsules:
            h = self._nodes[f"/manikin/capsule/{c.segment}"]
            T = frames.get(c.segment)
            if T is None:
                h.visible = False
                continue
            h.position = T[:3, 3]
            h.wxyz = rotation_to_wxyz(T[:3, :3])
            h.visible = self._layers["manikin"]
        # skeleton: parent origin -> child origin (the joint centre)
        segs, joints = [], {}
        for s in model.skeleton.segments:
            if s.parent and s.name in frames and s.parent in frames:
                segs.append([frames[s.parent][:3, 3], frames[s.name][:3, 3]])
                joints[s.joint] = frames[s.name][:3, 3]
        self._remove_prefix("/manikin/skeleton")
        if segs:
            self._add("/manikin/skeleton", sc.add_line_segments("/manikin/skeleton", np.asarray(segs),
                                                                 (40, 40, 40), thickness=0.006))
        self._remove_prefix("/manikin/joint/")
        levels = self.joint_levels(alt.id)
        for j, p in joints.items():
            lv = levels.get(j)
            col = _hex_rgb(level_color(lv)) if lv else _GREY
            name = f"/manikin/joint/{j}"
            self._add(name, sc.add_icosphere(name, radius=0.025, color=col, subdivisions=2, position=p,
                                             cast_shadow=False, receive_shadow=False))
        # task
        self._remove_prefix("/task/")
        t = r.task or {}
        if t.get("target_position"):
            p = np.asarray(t["target_position"], float)
            self._add("/task/target", sc.add_icosphere("/task/target", radius=0.02, color=(200, 0, 200),
                                                       position=p, cast_shadow=False))
            f = np.asarray(t.get("force") or [0, 0, 0], float)
            am = arrow_mesh(p, ARROW_M_PER_N * f)
            if am is not None:
                self._add("/task/force", _mesh(sc, "/task/force", am, (200, 0, 200)))
                self._add("/task/force_label", sc.add_label("/task/force_label", f"task {np.linalg.norm(f):.0f} N",
                                                            position=p + ARROW_M_PER_N * f))
        # support contacts
        self._remove_prefix("/contacts/")
        for k, c in enumerate(r.contacts):
            base = f"/contacts/{k}"
            pos, f = np.asarray(c.position, float), np.asarray(c.force, float)
            am = arrow_mesh(pos, ARROW_M_PER_N * f)
            if am is None:  # a zero force still gets its (degenerate) arrow node, as a point
                am = trimesh.creation.icosphere(subdivisions=1, radius=0.01)
                am.apply_translation(pos)
            self._add(f"{base}/arrow", _mesh(sc, f"{base}/arrow", am, (0, 120, 255)))
            self._add(f"{base}/label", sc.add_label(
                f"{base}/label", f"{c.site}: {np.linalg.norm(f):.0f} N", position=pos + ARROW_M_PER_N * f))
            region = self._region_outline(c.surface, pos, np.asarray(c.normal, float), c.region)
            self._add(f"{base}/region", sc.add_line_segments(f"{base}/region", region, (0, 120, 255),
                                                             thickness=0.006))
        # ground
        self._remove_prefix("/ground/")
        z0 = float(r.zmp[2]) if len(r.zmp) == 3 else 0.0
        if r.zmp:
            zmp = np.array([r.zmp[0], r.zmp[1], z0], float)
            self._add("/ground/zmp", sc.add_icosphere("/ground/zmp", radius=0.015, color=(255, 0, 0), position=zmp,
                                                      cast_shadow=False))
            g = np.asarray(r.ground_reaction_force or [0, 0, 0], float)
            am = arrow_mesh(zmp, ARROW_M_PER_N * g)
            if am is not None:
                self._add("/ground/arrow", _mesh(sc, "/ground/arrow", am, (0, 160, 0)))
                self._add("/ground/label", sc.add_label("/ground/label", f"ground {np.linalg.norm(g):.0f} N",
                                                        position=zmp + ARROW_M_PER_N * g))
        for key, poly, col in (("bos", r.base_of_support, (90, 90, 90)), ("fsr", r.fsr, (255, 60, 60))):
            if len(poly) >= 3:
                p = np.column_stack([np.asarray(poly, float)[:, :2], np.full(len(poly), z0 + 0.002)])
                self._add(f"/ground/{key}", sc.add_line_segments(f"/ground/{key}", closed_polyline(p), col,
                                                                 thickness=0.005))

    def _region_outline(self, surface: str, position: np.ndarray, normal: np.ndarray,
                        region: list | None = None) -> np.ndarray:
        """Outline of the support region the solver used (``ContactResult.region``, a polygon);
        for older results the supporting feature (``"<object>/<feature>#k"`` -> the feature), else
        a 0.1 m square around the contact point in its tangent plane."""
        if region is not None and len(region) >= 3:
            return closed_polyline(np.asarray(region, float) + 0.002 * normal)
        feat_name = surface.split("#", 1)[0]
        if self._features is not None:
            try:
                f = self._features.by_name(feat_name)
            except (DhmPostureError, KeyError):
                f = None
            if f is not None and f.kind == "plane":
                return closed_polyline(np.asarray(f.boundary_world(), float) + 0.002 * normal)
        n = normal / max(float(np.linalg.norm(normal)), 1e-9)
        u, v = tangent_basis(n)
        sq = [position + 0.05 * (su * u + sv * v) + 0.002 * n for su, sv in ((1, 1), (-1, 1), (-1, -1), (1, -1))]
        return closed_polyline(np.asarray(sq))

    def joint_levels(self, alt_id: str) -> dict[str, str]:
        """Per joint, the LOW / MEDIUM / HIGH level used for its sphere's colour (effort, or
        compressive force of the task and support loads); joints without a level are grey."""
        alt = next(a for a in self._alternatives if a.id == alt_id)
        if self._colour_by == "effort":
            eff = self.assessment(alt_id).get("effort") or {}
            return dict(eff.get("joint_level") or {})
        r = alt.result
        loads: list[tuple[str, list[float]]] = []
        t = r.task or {}
        if t.get("end_effector") and t.get("force") and float(np.linalg.norm(t["force"])) > 0:
            loads.append((str(t["end_effector"]), list(map(float, t["force"]))))
        # the body exerts -SRF on the environment at each support
        loads += [(c.site, [-float(x) for x in c.force]) for c in r.contacts]
        if not loads or not r.segment_frames:
            return {}
        try:
            comp = compressive_forces(r, loads, model=self._model_for(r))
        except DhmPostureError:
            return {}
        return {c.joint: c.compressive_level for c in comp}  # type: ignore[union-attr]

    # ------------------------------------------------------------------ export
    def posed_scene(self, alt_id: str | None = None) -> trimesh.Scene:
        """The posed manikin (capsules) and the environment as one trimesh scene (world frame)."""
        alt_id = alt_id or self._selected
        alt = next((a for a in self._alternatives if a.id == alt_id), None)
        if alt is None:
            raise ViewerError(f"no alternative {alt_id!r} to export")
        scene = trimesh.Scene()
        if self.scenario is not None:
            for o in self.scenario.environment.objects:
                scene.add_geometry(o.mesh.copy(), node_name=f"env_{o.name}", geom_name=f"env_{o.name}")
        model = self._model_for(alt.result)
        for c in body_capsules(model):
            T = alt.result.segment_frames.get(c.segment)
            if T is None:
                continue
            m = capsule_mesh_local(c.p0_local, c.p1_local, c.radius)
            m.apply_transform(np.asarray(T, float))
            m.visual.face_colors = (*_BODY, 255)
            scene.add_geometry(m, node_name=c.segment, geom_name=c.segment)
        return scene

    def export(self, kind: str, alt_id: str | None = None) -> Path:
        """Write the selected (or ``alt_id``) posture as ``<id>.glb`` (posed manikin + environment)
        or ``posture_<id>.json`` into ``output_dir``; returns the file."""
        alt_id = alt_id or self._selected
        alt = next((a for a in self._alternatives if a.id == alt_id), None)
        if alt is None:
            raise ViewerError(f"no alternative {alt_id!r} to export")
        self.output_dir.mkdir(parents=True, exist_ok=True)
        if kind == "glb":
            path = self.output_dir / f"{alt.id}.glb"
            path.write_bytes(self.posed_scene(alt.id).export(file_type="glb"))
        elif kind == "json":
            path = self.output_dir / f"posture_{alt.id}.json"
            path.write_text(alt.result.to_json(indent=1))
        else:
            raise ViewerError(f"export kind {kind!r} must be 'glb' or 'json'")
        return path

    def _export(self, event: Any, kind: str) -> None:
        try:
            path = self.export(kind)
        except ViewerError as exc:
            self._set_status(str(exc))
            return
        self._set_status(f"written {path}")
        client = getattr(event, "client", None)
        if client is not None:
            client.send_file_download(path.name, path.read_bytes())


def _mesh(sc: Any, name: str, m: trimesh.Trimesh, color: tuple[int, int, int]) -> Any:
    return sc.add_mesh_simple(name, np.asarray(m.vertices, np.float32), np.asarray(m.faces, np.uint32), color=color,
                              cast_shadow=False, receive_shadow=False)


def _reba(rb: dict[str, Any] | None) -> str:
    if not rb:
        return "-"
    for k in ("score", "grand"):
        if k in rb:
            return str(rb[k])
    return "-"


def _layer_of(name: str) -> str | None:
    for layer, prefix in (("environment", "/env/"), ("features", "/features/"), ("manikin", "/manikin/capsule/"),
                          ("skeleton", "/manikin/skeleton"), ("joints", "/manikin/joint/"), ("task", "/task/"),
                          ("contacts", "/contacts/"), ("ground", "/ground/")):
        if name.startswith(prefix):
            return layer
    return None


def replace_alternatives(viewer: PostureViewer, postures: PostureSet) -> None:
    """Show the alternatives of ``postures`` (e.g. from an external solve) in ``viewer``."""
    with viewer._lock:
        viewer._alternatives = list(postures.alternatives)
        viewer._assess_cache.clear()
        if viewer._server is not None:
            viewer._refresh_dropdown()
            viewer.select(viewer._pick_default())

