"""End-to-end time of pipelines/reference.toml per stage, and the cached rerun (issue 8 §6).

Target: a rerun with nothing changed takes <= 1 s.  The baseline of the ratio is the first
(uncached) run measured in the same process.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def run() -> dict:
    from gaitlab import pipeline as pl

    ref = ROOT / "pipelines" / "reference.toml"
    out: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        first = pl.run(ref, Path(tmp) / "ref")
        t_first = time.perf_counter() - t0
        t0 = time.perf_counter()
        second = pl.run(ref, Path(tmp) / "ref")
        t_cached = time.perf_counter() - t0
    for r in first["stages"]:
        out[f"stage_{r.name}"] = {"value": r.seconds, "unit": "s", "baseline": t_first,
                                  "ratio": r.seconds / t_first if t_first else None,
                                  "note": f"{r.kind} stage; ratio = share of the whole uncached run"}
    assert all(r.status == "cached" for r in second["stages"])
    out["reference_cached_rerun"] = {"value": t_cached, "unit": "s", "baseline": t_first,
                                     "ratio": t_cached / t_first, "note": "target <= 1 s"}
    return out
