"""Benchmark: ingest cost on the largest C3D in GAITLAB_DATA, against plain ezc3d in the same run.

Metrics (best of :data:`REPEATS` runs each, wall time, value and baselines interleaved in one loop so that
they see the same machine state; :func:`bench.timing.best_interleaved`):

* ``ingest_vs_ezc3d``: :func:`gaitlab.stages.ingest.run` as called by default (structural validation, ezc3d in
  a child process with force-plate extraction, conversion to SI / lab frame, baselines, COP, trial
  directory, results.json, gaps.csv; no figure) / plain ``ezc3d.c3d(path)``; ``ingest_vs_ezc3d_plates``
  the same / ``ezc3d.c3d(path, extract_forceplat_data=True)`` (issue 16 target <= 1.5);
  ``ingest_with_figure_vs_ezc3d_plates`` the stage with ``figures=True`` (the overview PNG, drawn on request:
  ``gaitlab ingest --figures``, a pipeline's ``figures = true``).
* ``read_c3d_vs_ezc3d_plates``: :func:`gaitlab.io.c3d.read_c3d` (isolated) /
  ``ezc3d.c3d(path, extract_forceplat_data=True)`` -- the reader's own overhead.
* ``guard``: :func:`gaitlab.io.c3d_guard.inspect_c3d` alone vs plain ezc3d.
* ``cli_ingest_process``: ``gaitlab ingest`` as a new process (interpreter start and imports
  included; no figure, the CLI's default) / a new process running ``import ezc3d; ezc3d.c3d(path,
  extract_forceplat_data=True)``.

Run: ``python -m bench.bench_ingest`` (prints JSON); ``run()`` returns the dict.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

from bench.timing import best_interleaved

REPEATS = 5


def largest_c3d() -> Path | None:
    """The largest ``*.c3d`` under GAITLAB_DATA, or None."""
    from gaitlab.datasets import data_dir

    base = data_dir()
    if base is None:
        return None
    files = sorted(base.rglob("*.c3d"), key=lambda p: (p.stat().st_size, str(p)))
    return files[-1] if files else None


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
    with tempfile.TemporaryDirectory() as tmp:
        t = best_interleaved({
            "plain": lambda: ezc3d.c3d(str(path)),
            "plates": lambda: ezc3d.c3d(str(path), extract_forceplat_data=True),
            "reader": lambda: read_c3d(path),
            "guard": lambda: inspect_c3d(path),
            "stage": lambda: ingest(path, Path(tmp) / "trial"),
            "stage_fig": lambda: ingest(path, Path(tmp) / "trial_fig", figures=True),
        }, repeats=REPEATS)
        env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]))

        def cli() -> None:
            subprocess.run([sys.executable, "-m", "gaitlab", "-q", "ingest", str(path), "-o", str(Path(tmp) / "cli")],
                           check=True, capture_output=True, env=env)

        def bare() -> None:
            code = f"import ezc3d; ezc3d.c3d({str(path)!r}, extract_forceplat_data=True)"
            subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, env=env)

        proc = best_interleaved({"cli": cli, "bare": bare}, repeats=3)
    plain, plates, stage = t["plain"], t["plates"], t["stage"]
    return {
        "ingest_vs_ezc3d": _entry(stage, plain, "s", f"gaitlab.stages.ingest.run vs plain ezc3d.c3d() on {where}"),
        "ingest_vs_ezc3d_plates": _entry(stage, plates, "s", f"gaitlab.stages.ingest.run, default (read, checks, "
                                         f"trial directory, gaps.csv, results.json; no figure) vs ezc3d.c3d("
                                         f"extract_forceplat_data=True) on {where} (issue 16 target <= 1.5)"),
        "ingest_with_figure_vs_ezc3d_plates": _entry(t["stage_fig"], plates, "s", f"gaitlab.stages.ingest.run("
                                                     f"figures=True: the overview PNG, on request) vs "
                                                     f"ezc3d.c3d(extract_forceplat_data=True) on {where}"),
        "read_c3d_vs_ezc3d_plates": _entry(t["reader"], plates, "s", f"read_c3d (guard + isolated child + conversion) "
                                           f"vs ezc3d.c3d(extract_forceplat_data=True) on {where}"),
        "guard": _entry(t["guard"], plain, "s",
                        f"inspect_c3d (header + parameter walk) vs plain ezc3d.c3d() on {where}"),
        "cli_ingest_process": _entry(proc["cli"], proc["bare"], "s", f"'gaitlab ingest' process vs 'python -c "
                                     f"ezc3d.c3d(extract_forceplat_data=True)' process on {where} (best of 3)"),
    }


if __name__ == "__main__":
    print(json.dumps(run(), indent=2))
