"""``dhm-posture view``: inspect alternative postures in the browser (viser).

``SCENARIO_OR_RESULTS_DIR`` is a scenario file (``.yaml``; it is solved in the background and the
progress is shown in the panel) or a results folder written by ``dhm-posture solve`` (loaded; give
``--scenario`` to see the workstation meshes and to use the what-if controls; the verdicts and
time series of ``dhm-posture validate --series`` are shown and played back). The server runs
until Ctrl-C. A busy port is an error (exit status 2).
"""

from __future__ import annotations

import argparse
import threading
import time
from pathlib import Path

from dhm_posture.scenario import load_scenario

NAME = "view"
HELP = "inspect alternative postures of a scenario or a results folder in the browser"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("source", type=Path, metavar="SCENARIO_OR_RESULTS_DIR",
                   help="scenario file (.yaml) to solve, or results folder (with summary.json) to load")
    p.add_argument("--port", type=int, default=8080, help="port to serve on (default 8080)")
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1; 0.0.0.0 for all)")
    p.add_argument("--scenario", type=Path, default=None,
                   help="scenario file of a results folder (meshes, features and what-if controls)")
    p.add_argument("--variant", default=None, help="variant of the scenario")
    p.add_argument("-o", "--out", type=Path, default=Path("viewer_output"),
                   help="folder the export buttons write to (default viewer_output)")
    p.add_argument("--environment-map", action="store_true",
                   help="image-based lighting (nicer with a GPU; slow in software WebGL)")


def run(args: argparse.Namespace, *, stop_event: threading.Event | None = None) -> int:
    from dhm_posture.viewer import PostureViewer, ViewerError, load_results, load_validation

    src: Path = args.source
    scenario_file = args.scenario
    alternatives: list = []
    validation: dict = {}
    series: dict = {}
    if src.is_dir():
        alternatives = load_results(src)
        validation, series = load_validation(src)
    elif src.is_file():
        if scenario_file is not None:
            raise ViewerError(f"--scenario is only for a results folder; {src} is already a scenario file")
        scenario_file = src
    else:
        raise ViewerError(f"{src} is neither a scenario file nor a results folder")
    built = load_scenario(scenario_file).build(args.variant) if scenario_file is not None else None
    viewer = PostureViewer(alternatives, scenario=built, output_dir=args.out,
                           environment_map=bool(getattr(args, "environment_map", False)),
                           validation=validation, series=series)
    viewer.start(args.port, host=args.host)
    try:   # the announcement inside: a Ctrl-C right after it still stops cleanly
        print(f"viewer on http://{args.host}:{viewer.port} (Ctrl-C to stop)", flush=True)
        while stop_event is None or not stop_event.is_set():
            time.sleep(0.2)
    except KeyboardInterrupt:
        print("stopping the viewer", flush=True)
    finally:
        viewer.stop()
    return 0
