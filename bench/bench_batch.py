"""Batch speed-up on Dask: the same 8 trials with 1 and with 2 LocalCluster workers (issue 8 §4).

Target: >= 1.7x from 1 to 2 workers on 2 cores.  Both runs start a fresh cluster and fresh
output folders, so cluster start-up is included in both (it is what a user pays).
"""

from __future__ import annotations

import shutil
import tempfile
import time
from pathlib import Path

PIPE = """
[pipeline]
name = "bench-batch"
[inputs]
trial = "placeholder.c3d"
[stages.ingest]
input = "trial"
[stages.phases]
input = "ingest"
[stages.stiffness]
input = "ingest"
[stages.report]
"""

N_TRIALS = 8


def run() -> dict:
    from gaitlab import datasets
    from gaitlab.batch import run_batch

    src = datasets.path("btkdata", "PiG/PiG_Motion3_FF.c3d")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        trials = tmp / "trials"
        trials.mkdir()
        for i in range(N_TRIALS):
            shutil.copy(src, trials / f"trial{i:02d}.c3d")
        shutil.copy(src, tmp / "placeholder.c3d")
        pipe = tmp / "p.toml"
        pipe.write_text(PIPE)
        times, phases = {}, {}
        for workers in (1, 2):
            t0 = time.perf_counter()
            phases[workers] = {}
            rows = run_batch(str(pipe), str(trials / "*.c3d"), tmp / f"out{workers}", workers=workers,
                             timings=phases[workers])
            times[workers] = time.perf_counter() - t0
            bad = [r for r in rows if r["status"] != "ok"]
            if bad:
                raise RuntimeError(f"batch failed: {bad[0]['error']}")
    return {
        "batch_8_trials_2_workers": {
            "value": times[2], "unit": "s", "baseline": times[1], "ratio": times[1] / times[2],
            "note": f"speed-up 1 -> 2 workers on {N_TRIALS} PiG trials (ingest, phases, stiffness, report); "
                    "target >= 1.7 (cluster start-up and shutdown included)",
        },
        "batch_8_trials_compute_2_workers": {
            "value": phases[2]["compute"], "unit": "s", "baseline": phases[1]["compute"],
            "ratio": phases[1]["compute"] / phases[2]["compute"],
            "note": "the same runs, first submit to last result only (cluster start-up "
                    f"{phases[1]['cluster']:.2f} / {phases[2]['cluster']:.2f} s and shutdown "
                    f"{phases[1]['shutdown']:.2f} / {phases[2]['shutdown']:.2f} s excluded)",
        },
    }
