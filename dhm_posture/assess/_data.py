"""Access to the literature tables in ``assess/data/*.toml`` (loaded once, read-only)."""

from __future__ import annotations

import tomllib
from functools import cache
from importlib import resources
from typing import Any

__all__ = ["load_table"]


@cache
def load_table(name: str) -> dict[str, Any]:
    """Return the parsed TOML data file ``dhm_posture/assess/data/<name>.toml``.

    Args:
        name: file stem, e.g. ``"ocra"``, ``"rula"``, ``"reba"`` or ``"levels"``.
    """
    text = resources.files("dhm_posture.assess").joinpath("data", f"{name}.toml").read_text("utf-8")
    return tomllib.loads(text)
