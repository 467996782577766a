"""``dhm-posture cache``: size of the compiled-NLP cache (``SolverOptions(jit=True)``), and pruning it.

The cache holds the C libraries of the solver's stage NLPs, one per stage and problem structure
(see :mod:`dhm_posture.solve.compiled`). It is pruned to its limit after every build; this command
shows what it holds and prunes it on demand (``--prune``), to ``--max-mb`` or the configured limit.
"""

from __future__ import annotations

import argparse

NAME = "cache"
HELP = "show (and prune) the cache of compiled solver libraries"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--prune", action="store_true",
                   help="delete the least recently used libraries until the cache is within its limit")
    p.add_argument("--max-mb", type=float, default=None, metavar="MB",
                   help="the limit for --prune [MB] (default: $DHM_POSTURE_CACHE_MAX_MB or 2000; 0: delete "
                        "every library not used in the last hour)")


def run(args: argparse.Namespace) -> int:
    from dhm_posture.errors import DhmPostureError
    from dhm_posture.solve.compiled import cache_info, cache_max_bytes, prune_cache

    if args.max_mb is not None and not args.max_mb >= 0:
        raise DhmPostureError(f"--max-mb {args.max_mb:g}: give a size >= 0 in MB")
    limit = cache_max_bytes() if args.max_mb is None else int(args.max_mb * 1_000_000)
    if args.prune:
        info = prune_cache(limit)
        print(f"removed {len(info.removed)} item(s), {info.freed_bytes / 1e6:.1f} MB")
    else:
        info = cache_info()
    print(f"{info.folder}: {info.n_libraries} libraries, {info.total_bytes / 1e6:.1f} MB (limit {limit / 1e6:g} MB)")
    return 0
