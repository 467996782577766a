"""Plots and an HTML page of a sweep run (``dhm-posture sweep-report RUN_DIR``).

Three PNG figures (matplotlib, Agg backend) and ``sweep_report.html`` next to them:

* ``lambda_overall.png`` - lambda_overall of the best feasible posture against the x factor (e.g.
  table height), one line per level of the group factor (e.g. manikin): the median over the other
  factors, with their min-max band;
* ``support_share.png`` - share of cases that need support, and share of feasible cases, against
  the x factor per group;
* ``supports.png`` - the supports of the best postures: cases per support combination, stacked by group.

The page holds the terminal summary, the figures and the table of cases (factors, status,
supports, lambda_overall, ZMP margin, RULA / REBA, the joint compressive-force level, the posture
file, the reason).
"""

from __future__ import annotations

import html
import json
import os
import statistics
from collections import Counter
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from dhm_posture.sweep.store import atomic_write, read_run
from dhm_posture.sweep.summary import factors_of, format_summary, group_factor, ordered_levels, x_factor

__all__ = ["write_sweep_report"]


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _groups(rows: Sequence[Mapping[str, Any]], g: str | None) -> dict[Any, list[Mapping[str, Any]]]:
    out: dict[Any, list[Mapping[str, Any]]] = {}
    for r in rows:
        out.setdefault(r[f"f_{g}"] if g else "all cases", []).append(r)
    return {k: out[k] for k in ordered_levels(list(out))}


def _by_x(rs: Sequence[Mapping[str, Any]], x: str) -> dict[Any, list[Mapping[str, Any]]]:
    out: dict[Any, list[Mapping[str, Any]]] = {}
    for r in rs:
        out.setdefault(r[f"f_{x}"], []).append(r)
    return {k: out[k] for k in ordered_levels(list(out))}


def _xbins(rows: Sequence[Mapping[str, Any]], x: str, n_max: int = 12) -> Any:
    """Bin edges for a continuous x (Latin hypercube): None when x has few distinct values."""
    import numpy as np

    vals = sorted({float(r[f"f_{x}"]) for r in rows})
    if len(vals) <= n_max:
        return None
    return np.linspace(vals[0], vals[-1], n_max + 1)


def _series(rs: Sequence[Mapping[str, Any]], x: str, edges: Any,
            value: Any) -> tuple[list[float], list[list[float]]]:
    """x positions and the values at each (binned when ``edges`` is given)."""
    import numpy as np

    if edges is None:
        bx = _by_x(rs, x)
        return [float(k) for k in bx], [[v for r in bx[k] if (v := value(r)) is not None] for k in bx]
    xs, vs = [], []
    for i in range(len(edges) - 1):
        lo, hi = edges[i], edges[i + 1]
        sel = [r for r in rs if lo <= float(r[f"f_{x}"]) < hi or (i == len(edges) - 2 and float(r[f"f_{x}"]) == hi)]
        if sel:
            xs.append(float(np.mean([float(r[f"f_{x}"]) for r in sel])))
            vs.append([v for r in sel if (v := value(r)) is not None])
    return xs, vs


_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")
_STYLES = ("-", "--", "-.", ":")


def _style(k: int) -> dict[str, Any]:
    """Marker and line style of the k-th group (overlapping groups stay distinguishable)."""
    return {"marker": _MARKERS[k % len(_MARKERS)], "linestyle": _STYLES[(k // len(_MARKERS) + k) % len(_STYLES)],
            "markersize": 7 - 0.5 * (k % 4), "alpha": 0.9}


def _lambda_plot(rows: Sequence[Mapping[str, Any]], x: str | None, g: str | None, path: Path) -> None:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    groups = _groups(rows, g)
    if x is None:
        names = [str(k) for k in groups]
        vals = [[r["lambda_overall"] for r in rs if r["lambda_overall"] is not None] for rs in groups.values()]
        ax.boxplot([v or [float("nan")] for v in vals], labels=names)
        ax.set_xlabel(g or "")
    else:
        edges = _xbins(rows, x)
        for k, (level, rs) in enumerate(groups.items()):
            xs, vs = _series(rs, x, edges, lambda r: r["lambda_overall"])
            keep = [(a, v) for a, v in zip(xs, vs, strict=True) if v]
            if not keep:
                continue
            xa = [a for a, _ in keep]
            line = ax.plot(xa, [statistics.median(v) for _, v in keep], label=str(level), **_style(k))[0]
            ax.fill_between(xa, [min(v) for _, v in keep], [max(v) for _, v in keep], color=line.get_color(),
                            alpha=0.15, linewidth=0)
        ax.set_xlabel(x)
        if len(groups) > 1:
            ax.legend(title=g, fontsize=8)
    ax.set_ylabel("lambda_overall of the best posture [-]")
    ax.set_title("Joint effort (median over the other factors; band: min-max)", fontsize=10)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _share_plot(rows: Sequence[Mapping[str, Any]], x: str | None, g: str | None, path: Path) -> None:
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    groups = _groups(rows, g)
    for ax, (what, fn) in zip(axes, (("needing support", lambda r: 1.0 if r["support_needed"] else 0.0),
                                     ("feasible", lambda r: 1.0 if r["status"] == "feasible" else 0.0)),
                              strict=True):
        if x is None:
            ax.bar([str(k) for k in groups], [100 * sum(map(fn, rs)) / len(rs) for rs in groups.values()])
            ax.set_xlabel(g or "")
        else:
            edges = _xbins(rows, x)
            for k, (level, rs) in enumerate(groups.items()):
                xs, vs = _series(rs, x, edges, fn)
                ax.plot(xs, [100 * sum(v) / len(v) if v else float("nan") for v in vs], label=str(level),
                        **_style(k))
            ax.set_xlabel(x)
        ax.set_title(f"share of cases {what} [%]", fontsize=10)
        ax.set_ylim(-5, 105)
        ax.grid(alpha=0.3)
    if x is not None and len(groups) > 1:
        axes[1].legend(title=g, fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _supports_plot(rows: Sequence[Mapping[str, Any]], g: str | None, path: Path) -> None:
    plt = _plt()
    feas = [r for r in rows if r["status"] == "feasible"]
    labels = [k for k, _ in Counter(r["support_label"] for r in feas).most_common()]
    fig, ax = plt.subplots(figsize=(8, 0.5 * max(3, len(labels)) + 1.5))
    left = [0] * len(labels)
    for level, rs in _groups(feas, g).items():
        c = Counter(r["support_label"] for r in rs)
        w = [c.get(k, 0) for k in labels]
        ax.barh(labels, w, left=left, label=str(level))
        left = [a + b for a, b in zip(left, w, strict=True)]
    ax.invert_yaxis()
    ax.set_xlabel("cases (best feasible posture)")
    ax.set_title("Supports chosen", fontsize=10)
    if g is not None and labels:
        ax.legend(title=g, fontsize=8)
    ax.grid(alpha=0.3, axis="x")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _cell(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.4g}"
    return html.escape(str(v))


def write_sweep_report(run_dir: str | Path, out_dir: str | Path | None = None) -> Path:
    """Write the figures and ``sweep_report.html`` of a run.

    Args:
        run_dir: the run directory (``sweep.sqlite``, ``postures/``).
        out_dir: where to write (default: ``run_dir``).

    Returns:
        The HTML file.

    Raises:
        SweepError: ``run_dir`` is not a sweep run directory.
    """
    run = Path(run_dir)
    meta, rows = read_run(run)
    out = Path(out_dir) if out_dir is not None else run
    out.mkdir(parents=True, exist_ok=True)
    factors = factors_of(meta)
    report = json.loads(meta.get("report", "{}"))
    g = group_factor(factors, report)
    x = x_factor(factors, rows, report, exclude=g)
    figs = {"lambda_overall.png": "Joint effort against " + (x or g or "case"),
            "support_share.png": "Support needed / feasible",
            "supports.png": "Supports chosen"}
    if rows:
        _lambda_plot(rows, x, g, out / "lambda_overall.png")
        _share_plot(rows, x, g, out / "support_share.png")
        _supports_plot(rows, g, out / "supports.png")
    summary = format_summary(rows, factors, report=report, title=f"sweep {meta.get('name', '')} "
                                                                 f"({meta.get('spec_hash', '')[:12]})")
    fnames = [f["name"] for f in factors]
    head = ["case", *fnames, "status", "supports", "lambda_overall", "ZMP margin [mm]", "max joint", "RULA",
            "REBA", "compression", "posture", "reason"]
    body = []
    rel = os.path.relpath(run, out)
    for r in rows:
        link = "-"
        if r["posture_file"]:
            href = html.escape(str(Path(rel) / r["posture_file"]))
            link = f'<a href="{href}">{html.escape(Path(r["posture_file"]).name)}</a>'
        margin = None if r["fsr_margin_m"] is None else 1000 * r["fsr_margin_m"]
        cells = [_cell(r["case_id"]), *(_cell(r[f"f_{n}"]) for n in fnames), _cell(r["status"]),
                 _cell(r["support_label"] or "-"), _cell(r["lambda_overall"]), _cell(margin),
                 _cell(f"{r['max_joint']} {r['max_joint_lambda']:.3f}" if r["max_joint_lambda"] is not None else None),
                 _cell(r["rula_grand"]), _cell(r["reba_score"]),
                 _cell(f"{r['compression_level']} {r['compression_joint']} {r['compression_ratio']:.2f}"
                       if r.get("compression_ratio") is not None and r.get("compression_joint") else
                       r.get("compression_level")), link, _cell(r["reason"] or "")]
        body.append("<tr>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
    imgs = "".join(f'<figure><img src="{k}" alt="{html.escape(v)}"><figcaption>{html.escape(v)}</figcaption></figure>'
                   for k, v in figs.items() if rows)
    page = f"""<!doctype html>
<html><head><meta charset="utf-8"><title>Sweep {html.escape(meta.get('name', ''))}</title>
<style>body{{font-family:sans-serif;margin:1.5em;}} pre{{background:#f4f4f4;padding:.8em;overflow-x:auto;}}
table{{border-collapse:collapse;font-size:12px;}} td,th{{border:1px solid #ccc;padding:2px 6px;text-align:left;}}
figure{{display:inline-block;margin:0 1em 1em 0;}} img{{max-width:100%;}}</style></head>
<body><h1>Sweep {html.escape(meta.get('name', ''))}</h1>
<p>Run directory <code>{html.escape(str(run))}</code>; spec hash <code>{html.escape(meta.get('spec_hash', ''))}</code>;
lambda_overall is the overall joint effort of the best feasible posture of each case (lower is better).</p>
<pre>{html.escape(summary)}</pre>
{imgs}
<h2>Cases</h2>
<table><tr>{''.join(f'<th>{html.escape(h)}</th>' for h in head)}</tr>
{chr(10).join(body)}
</table></body></html>
"""
    path = out / "sweep_report.html"
    atomic_write(path, page.encode())
    return path
