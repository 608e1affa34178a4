"""Benchmark: ingest cost on the largest C3D in GAITLAB_DATA, against plain ezc3d in the same run.

Metrics (median of :data:`REPEATS` runs each, wall time):

* ``ingest_vs_ezc3d``: :func:`gaitlab.stages.ingest.run` (structural validation, ezc3d in a child
  process with force-plate extraction, conversion to SI / lab frame, baselines, COP, trial
  directory, results.json, gaps.csv, overview PNG) / plain ``ezc3d.c3d(path)``.
* ``read_c3d_vs_ezc3d_plates``: :func:`gaitlab.io.c3d.read_c3d` (isolated) /
  ``ezc3d.c3d(path, extract_forceplat_data=True)`` -- the reader's own overhead.
* ``guard``: :func:`gaitlab.io.c3d_guard.inspect_c3d` alone vs plain ezc3d.
* ``cli_ingest_process``: ``gaitlab ingest`` as a new process (interpreter start and imports
  included) / a new process running ``import ezc3d; ezc3d.c3d(path)``.

Run: ``python -m bench.bench_ingest`` (prints JSON); ``run()`` returns the dict.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

REPEATS = 5


def largest_c3d() -> Path | None:
    """The largest ``*.c3d`` under GAITLAB_DATA, or None."""
    from gaitlab.datasets import data_dir

    base = data_dir()
    if base is None:
        return None
    files = sorted(base.rglob("*.c3d"), key=lambda p: (p.stat().st_size, str(p)))
    return files[-1] if files else None


def _median(fn, repeats: int = REPEATS) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _entry(value: float, baseline: float, unit: str, note: str) -> dict[str, Any]:
    return {"value": value, "unit": unit, "baseline": baseline, "ratio": value / baseline if baseline else None,
            "note": note}


def run() -> dict[str, Any]:
    import ezc3d

    from gaitlab.io.c3d import read_c3d
    from gaitlab.io.c3d_guard import inspect_c3d
    from gaitlab.stages.ingest import run as ingest

    path = largest_c3d()
    if path is None:
        skip = {"value": None, "unit": "s", "baseline": None, "ratio": None,
                "note": "skipped: GAITLAB_DATA unset or holds no C3D"}
        return {"ingest_vs_ezc3d": skip}
    size = path.stat().st_size
    where = f"{path.name} ({size / 1e6:.2f} MB)"
    ezc3d.c3d(str(path))  # warm the page cache and the import
    plain = _median(lambda: ezc3d.c3d(str(path)))
    plates = _median(lambda: ezc3d.c3d(str(path), extract_forceplat_data=True))
    reader = _median(lambda: read_c3d(path))
    guard = _median(lambda: inspect_c3d(path))
    with tempfile.TemporaryDirectory() as tmp:
        stage = _median(lambda: ingest(path, Path(tmp) / "trial"))
        env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]))

        def cli() -> None:
            subprocess.run([sys.executable, "-m", "gaitlab", "-q", "ingest", str(path), "-o", str(Path(tmp) / "cli")],
                           check=True, capture_output=True, env=env)

        def bare() -> None:
            subprocess.run([sys.executable, "-c", f"import ezc3d; ezc3d.c3d({str(path)!r})"], check=True,
                           capture_output=True, env=env)

        cli_t = _median(cli, 3)
        bare_t = _median(bare, 3)
    return {
        "ingest_vs_ezc3d": _entry(stage, plain, "s", f"gaitlab.stages.ingest.run vs plain ezc3d.c3d() on {where}"),
        "read_c3d_vs_ezc3d_plates": _entry(reader, plates, "s", f"read_c3d (guard + isolated child + conversion) vs "
                                           f"ezc3d.c3d(extract_forceplat_data=True) on {where}"),
        "guard": _entry(guard, plain, "s", f"inspect_c3d (header + parameter walk) vs plain ezc3d.c3d() on {where}"),
        "cli_ingest_process": _entry(cli_t, bare_t, "s", f"'gaitlab ingest' process vs 'python -c ezc3d.c3d()' "
                                     f"process on {where} (median of 3)"),
    }


if __name__ == "__main__":
    print(json.dumps(run(), indent=2))
