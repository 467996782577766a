"""The terminal summary of a sweep: status counts, a table per level of one factor, supports chosen.

Works on the stored rows (:meth:`~dhm_posture.sweep.store.SweepStore.rows`) and the factor list
kept in the database's ``meta`` table, so it needs neither the spec file nor the scenario.
"""

from __future__ import annotations

import json
import statistics
from collections import Counter
from collections.abc import Mapping, Sequence
from typing import Any

__all__ = ["format_summary", "group_factor", "x_factor"]


def _is_num(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def group_factor(factors: Sequence[Mapping[str, str]], report: Mapping[str, Any] | None = None) -> str | None:
    """The factor whose levels are grouped: ``report.group``, else the one setting the manikin
    (or its sex / percentile), else None."""
    if report and report.get("group"):
        return str(report["group"])
    for target in ("manikin", "manikin.percentile", "manikin.sex"):
        for f in factors:
            if f["set"] == target:
                return f["name"]
    return None


def x_factor(factors: Sequence[Mapping[str, str]], rows: Sequence[Mapping[str, Any]],
             report: Mapping[str, Any] | None = None, *, exclude: str | None = None) -> str | None:
    """The factor on the x axis of plots: ``report.x``, else the first numeric factor with more than
    one value (other than ``exclude``), else None."""
    if report and report.get("x"):
        return str(report["x"])
    for f in factors:
        if f["name"] == exclude:
            continue
        vals = {r[f"f_{f['name']}"] for r in rows}
        if len(vals) > 1 and all(_is_num(v) for v in vals):
            return f["name"]
    return None


def _fmt(v: float | None, digits: int = 3) -> str:
    return "-" if v is None else f"{v:.{digits}f}"


def _table(head: Sequence[str], body: Sequence[Sequence[str]]) -> list[str]:
    widths = [max(len(h), *(len(b[i]) for b in body)) if body else len(h) for i, h in enumerate(head)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(head, widths, strict=True)),
             "  ".join("-" * w for w in widths)]
    lines += ["  ".join(c.ljust(w) for c, w in zip(b, widths, strict=True)) for b in body]
    return [line.rstrip() for line in lines]


def ordered_levels(values: Sequence[Any]) -> list[Any]:
    """Distinct values: sorted when all are numbers, else in order of first appearance (case order
    follows the spec's level order)."""
    seen = list(dict.fromkeys(values))
    return sorted(seen) if all(_is_num(v) for v in seen) else seen


def format_summary(rows: Sequence[Mapping[str, Any]], factors: Sequence[Mapping[str, str]], *,
                   report: Mapping[str, Any] | None = None, title: str = "") -> str:
    """The summary table.

    Args:
        rows: stored cases.
        factors: ``[{"name": ..., "set": ...}]`` (the ``factors`` entry of the database's meta).
        report: the spec's ``report`` choices (``group``).
        title: first line.

    Returns:
        Text: status counts; per level of the group factor the cases, feasible ones, share needing
        support, lambda_overall min / median / max of the feasible ones and the most common
        supports; then the supports chosen and the reasons of infeasible and failed cases.
    """
    lines = [title] if title else []
    st = Counter(r["status"] for r in rows)
    lines.append(f"{len(rows)} cases: feasible {st.get('feasible', 0)}, infeasible {st.get('infeasible', 0)}, "
                 f"error {st.get('error', 0)}")
    g = group_factor(factors, report)
    groups: dict[Any, list[Mapping[str, Any]]] = {}
    for r in rows:
        groups.setdefault(r[f"f_{g}"] if g else "all", []).append(r)
    body = []
    for level in ordered_levels(list(groups)):
        rs = groups[level]
        lam = [r["lambda_overall"] for r in rs if r["status"] == "feasible" and r["lambda_overall"] is not None]
        need = [r for r in rs if r["support_needed"]]
        sup = Counter(r["support_label"] for r in rs if r["status"] == "feasible")
        top = sup.most_common(1)[0] if sup else None
        body.append([str(level), str(len(rs)), str(sum(r["status"] == "feasible" for r in rs)),
                     f"{100 * len(need) / len(rs):.0f} %", _fmt(min(lam) if lam else None),
                     _fmt(statistics.median(lam) if lam else None), _fmt(max(lam) if lam else None),
                     f"{top[0]} ({top[1]})" if top else "-"])
    lines.append("")
    lines += _table([g or "group", "cases", "feasible", "support needed", "lambda min", "median", "max",
                     "most common supports (cases)"], body)
    sup = Counter(r["support_label"] for r in rows if r["status"] == "feasible")
    if sup:
        lines.append("")
        lines += _table(["supports chosen (best posture)", "cases"], [[k, str(v)] for k, v in sup.most_common()])
    why = Counter((r["status"], r["reason_code"] or "?") for r in rows if r["status"] != "feasible")
    if why:
        lines.append("")
        lines += _table(["status", "reason", "cases"], [[s, c, str(n)] for (s, c), n in why.most_common()])
    return "\n".join(lines)


def factors_of(meta: Mapping[str, str]) -> list[dict[str, str]]:
    """The factor list kept in a database's ``meta``."""
    return list(json.loads(meta["factors"]))
