"""The README's Python snippets run as written (so the documentation stays true to the code)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest


def test_readme_snippets_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    text = (Path(__file__).parent.parent / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.DOTALL)
    assert len(blocks) >= 2
    monkeypatch.chdir(tmp_path)  # snippets may write files; they read the shipped environments
    (tmp_path / "environments").symlink_to(Path(__file__).parent.parent / "environments")
    namespace: dict[str, object] = {}
    for block in blocks:
        exec(compile(block, "README.md", "exec"), namespace)  # noqa: S102
    assert (tmp_path / "posture.json").exists()
