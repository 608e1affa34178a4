"""Corrupt C3D files through the CLI (issue 2 §3): time and memory of ``gaitlab info --json`` on broken files.

tests/test_corrupt.py checks what the CLI does with each file (exit 3, one ``gaitlab: error: FILE: ...`` line on
stderr, nothing on stdout); how long it takes and how much memory it uses is measured here, as ratios to a
baseline run in the same loop: a new process reading the *intact* file with ``ezc3d.c3d(path)`` -- what any
C3D tool costs at least.  Issue 2 §3's budget for any bad file is 2 s and 1 GB (the hazards it guards against,
measured on ezc3d 1.7.2: 50 random bytes in the parameter section made ezc3d allocate 12.6 GB and run 10-20 s).

The corrupt files (as in the test): empty, cut in half, 50 random bytes (seed 7) in the parameter section, a
text file named .c3d, an unknown extension; cut from the c3d.org PlugInC3D sample when GAITLAB_DATA has it,
else from a synthetic walk written by :func:`gaitlab.io.c3d.write_c3d`.

* ``corrupt_cli_worst_s``: the slowest of the five ``gaitlab info`` processes (best of :data:`REPEATS` each,
  interleaved with the baseline) vs the ezc3d process on the intact file.
* ``corrupt_cli_peak_rss_mb``: the largest peak RSS of those processes (``os.wait4``: the process and the
  ezc3d reader child it waits for) vs the baseline process's.

Run: ``python -m bench.bench_corrupt`` (prints JSON); ``run()`` returns the dict.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

REPEATS = 3
#: Issue 2 §3: the budget of any bad file, s and bytes (reported beside the ratios).
BUDGET_S, BUDGET_BYTES = 2.0, 1 << 30


def _source(tmp: Path) -> Path:
    from gaitlab import datasets

    if datasets.available("btkdata", "c3d.org/sample09/PlugInC3D.c3d"):
        return datasets.path("btkdata", "c3d.org/sample09/PlugInC3D.c3d")
    from gaitlab import synth
    from gaitlab.io.c3d import write_c3d

    return write_c3d(synth.walk(n_strides=3).to_trial("per_foot").with_(events=[]), tmp / "synthetic.c3d")


def cases(src: Path) -> dict[str, bytes]:
    """The corrupt files' names and bytes, cut from ``src`` (as tests/test_corrupt.py builds them)."""
    import numpy as np

    from gaitlab.io.c3d_guard import inspect_c3d

    b = src.read_bytes()
    ps = (inspect_c3d(src).parameter_block - 1) * 512
    bad = bytearray(b)
    bad[ps + 4:ps + 54] = np.random.default_rng(7).integers(0, 256, 50, dtype=np.uint8).tobytes()
    return {"empty.c3d": b"", "cut.c3d": b[: len(b) // 2], "params.c3d": bytes(bad),
            "notc3d.c3d": b"hello world\n" * 100, "unknown.xyz": b"\x00\x01\x02"}


def _process(args: list[str], env: dict[str, str]) -> tuple[float, int, int]:
    """Wall time s, peak RSS bytes (the process and its waited-for children) and exit code of one process."""
    t0 = time.perf_counter()
    p = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    _, status, usage = os.wait4(p.pid, 0)
    dt = time.perf_counter() - t0
    p.returncode = os.waitstatus_to_exitcode(status)
    return dt, usage.ru_maxrss * 1024, p.returncode  # ru_maxrss: kB on Linux


def run() -> dict[str, Any]:
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]))
    with tempfile.TemporaryDirectory() as tmp:
        src = _source(Path(tmp))
        files = {}
        for name, data in cases(src).items():
            files[name] = Path(tmp) / name
            files[name].write_bytes(data)
        jobs = {name: [sys.executable, "-m", "gaitlab", "info", str(p), "--json"] for name, p in files.items()}
        jobs["baseline"] = [sys.executable, "-c", f"import ezc3d; ezc3d.c3d({str(src)!r})"]
        best = dict.fromkeys(jobs, float("inf"))
        rss = dict.fromkeys(jobs, 0)
        for _ in range(REPEATS):
            for name, args in jobs.items():
                dt, peak, code = _process(args, env)
                if code != (0 if name == "baseline" else 3):
                    raise RuntimeError(f"{name}: exit code {code}; expected {0 if name == 'baseline' else 3}")
                best[name], rss[name] = min(best[name], dt), max(rss[name], peak)
    worst = max((k for k in files), key=lambda k: best[k])
    big = max((k for k in files), key=lambda k: rss[k])
    where = f"{len(files)} corrupt files cut from {src.name}"
    return {
        "corrupt_cli_worst_s": {
            "value": best[worst], "unit": "s", "baseline": best["baseline"], "ratio": best[worst] / best["baseline"],
            "note": f"slowest 'gaitlab info --json' process on {where} ({worst}; every one exits 3) vs a process "
                    f"running ezc3d.c3d() on the intact file; best of {REPEATS}, interleaved; issue 2 budget "
                    f"{BUDGET_S:g} s: {'within' if best[worst] < BUDGET_S else 'OVER'}"},
        "corrupt_cli_peak_rss_mb": {
            "value": rss[big] / 1e6, "unit": "MB", "baseline": rss["baseline"] / 1e6,
            "ratio": rss[big] / rss["baseline"],
            "note": f"largest peak RSS of those processes ({big}; os.wait4: the process and its reader child) vs the "
                    f"ezc3d process's; issue 2 budget {BUDGET_BYTES >> 20} MB: "
                    f"{'within' if rss[big] < BUDGET_BYTES else 'OVER'}"},
    }


if __name__ == "__main__":  # pragma: no cover
    print(json.dumps(run(), indent=2))
