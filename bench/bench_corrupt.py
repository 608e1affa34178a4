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
* ``corrupt_cli_peak_rss_mb``: the largest peak RSS of those processes vs the baseline process's: each
  process reports at exit its own ``VmHWM`` and the largest of the children it waited for (the ezc3d reader);
  ``os.wait4`` / ``RUSAGE_CHILDREN`` in this process would not do: a child started by this (large) process
  inherits its peak RSS through fork and exec.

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


#: Run in each measured process first: at exit it writes its peak RSS (its own VmHWM, or the largest child's)
#: in kB to the file named by BENCH_RSS_FILE, then runs argv[1:] (``-m module args`` or ``-c code``).
_WRAP = """
import atexit, os, resource, runpy, sys
def _peak():
    with open('/proc/self/status') as fh:
        own = int(next(line for line in fh if line.startswith('VmHWM')).split()[1])
    kids = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    with open(os.environ['BENCH_RSS_FILE'], 'w') as fh:
        fh.write(str(max(own, kids)))
atexit.register(_peak)
if sys.argv[1] == '-m':
    sys.argv = sys.argv[2:]
    runpy.run_module(sys.argv[0], run_name='__main__', alter_sys=True)
else:
    exec(sys.argv[2])
"""


def _process(args: list[str], env: dict[str, str], rss_file: Path) -> tuple[float, int, int]:
    """Wall time s, peak RSS bytes (the process and its waited-for children) and exit code of one process
    (``args``: ``["-m", module, ...]`` or ``["-c", code]``)."""
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-c", _WRAP, *args], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                       env=dict(env, BENCH_RSS_FILE=str(rss_file)), check=False)
    dt = time.perf_counter() - t0
    return dt, int(rss_file.read_text()) * 1024, r.returncode


def run() -> dict[str, Any]:
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]))
    with tempfile.TemporaryDirectory() as tmp:
        src = _source(Path(tmp))
        files = {}
        for name, data in cases(src).items():
            files[name] = Path(tmp) / name
            files[name].write_bytes(data)
        jobs = {name: ["-m", "gaitlab", "info", str(p), "--json"] for name, p in files.items()}
        jobs["baseline"] = ["-c", f"import ezc3d; ezc3d.c3d({str(src)!r})"]
        best = dict.fromkeys(jobs, float("inf"))
        rss = dict.fromkeys(jobs, 0)
        for _ in range(REPEATS):
            for name, args in jobs.items():
                dt, peak, code = _process(args, env, Path(tmp) / "rss.txt")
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
            "note": f"largest peak RSS of those processes ({big}; VmHWM of the process or of its reader child) vs "
                    f"the ezc3d process's; issue 2 budget {BUDGET_BYTES >> 20} MB: "
                    f"{'within' if rss[big] < BUDGET_BYTES else 'OVER'}"},
    }


if __name__ == "__main__":  # pragma: no cover
    print(json.dumps(run(), indent=2))
