"""Support-mutable kinematic tree: any segment can be the root (the primary support).

The canonical tree is rooted at the pelvis. Re-rooting at another segment reverses the
parent-child relation along the path from the new root to the pelvis; each joint keeps its
canonical parent, child and Euler sequence, so a named joint angle means the same thing whatever
the root. A reversed joint is traversed with the inverse of its canonical transform.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

from dhm_posture.errors import UnknownSegment
from dhm_posture.model.skeleton import Skeleton

__all__ = ["Step", "Traversal", "traverse"]


@dataclass(frozen=True)
class Step:
    """One segment reached in a traversal from the root.

    Attributes:
        segment: the segment reached.
        via: the joint it is reached through (``None`` for the root).
        prev: the segment it is reached from (its parent in the re-rooted tree).
        reversed: ``True`` when ``segment`` is the joint's canonical *parent*.
    """

    segment: str
    via: str | None
    prev: str | None
    reversed: bool


@dataclass(frozen=True)
class Traversal:
    """Breadth-first order of the segments from ``root``; ``steps[0]`` is the root."""

    root: str
    steps: tuple[Step, ...]

    def subtree(self, segment: str) -> tuple[str, ...]:
        """Segments distal to ``segment`` as seen from the root, ``segment`` included."""
        children: dict[str, list[str]] = {}
        for s in self.steps[1:]:
            children.setdefault(s.prev, []).append(s.segment)  # type: ignore[arg-type]
        out, todo = [], [segment]
        while todo:
            cur = todo.pop()
            out.append(cur)
            todo.extend(children.get(cur, ()))
        return tuple(out)


def traverse(skeleton: Skeleton, root: str) -> Traversal:
    """Breadth-first traversal of ``skeleton`` from ``root``.

    Raises:
        UnknownSegment: ``root`` is not a segment of the skeleton.
    """
    names = [s.name for s in skeleton.segments]
    if root not in names:
        raise UnknownSegment(root, names)
    adj: dict[str, list[tuple[str, str, bool]]] = {n: [] for n in names}
    for j in skeleton.joints:
        adj[j.parent].append((j.child, j.name, False))
        adj[j.child].append((j.parent, j.name, True))
    steps = [Step(root, None, None, False)]
    seen = {root}
    queue = deque([root])
    while queue:
        cur = queue.popleft()
        for nxt, joint, rev in adj[cur]:
            if nxt not in seen:
                seen.add(nxt)
                steps.append(Step(nxt, joint, cur, rev))
                queue.append(nxt)
    return Traversal(root, tuple(steps))
