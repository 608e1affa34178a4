"""Timing helpers shared by the benchmarks: best-of-N wall time, alone or interleaved with baselines."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

#: Default repeats (best of).
REPEATS = 5


def best(fn: Callable[[], Any], repeats: int = REPEATS) -> float:
    """Shortest wall time of ``repeats`` calls of ``fn``, s."""
    out = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out = min(out, time.perf_counter() - t0)
    return out


def best_interleaved(fns: dict[str, Callable[[], Any]], repeats: int = REPEATS) -> dict[str, float]:
    """Shortest wall time of each function, s, calling them in turn ``repeats`` times: a value and its
    baseline see the same machine state (on a shared host the speed drifts by +-15 % over minutes)."""
    out = dict.fromkeys(fns, float("inf"))
    for _ in range(repeats):
        for k, fn in fns.items():
            t0 = time.perf_counter()
            fn()
            out[k] = min(out[k], time.perf_counter() - t0)
    return out
