"""Benchmark: echo-controller step latency and training time (issue 5 §4, §5).

* ``controller_step``: µs per :meth:`gaitlab.echo.EchoController.step` (ring buffer + 40-128-128-1
  MLP + de-standardisation), one BLAS thread (one core), median of 7 repeats of 5000 steps.
  Baseline in the same run: the bare matrix-vector products of the same sizes on a preallocated
  vector (``np.dot(x, W0, out)``, ``np.dot(h, W1, out)``, ``np.dot(h, W2, out)``) — the floor of any
  numpy implementation.  Target: <= 50 µs per step.
* ``train_xsens_opensense``: wall time of ``gaitlab.stages.echo.train`` on ``xsens_opensense``
  (read + angles + resample + MLP training + baselines + model files), BLAS at one thread; baseline:
  the same data read and prepared without training.  Target: <= 60 s on 2 cores.  Skipped (value
  None) when the dataset is absent.

Run: ``.venv/bin/python -m bench.bench_echo`` (prints JSON); ``run()`` returns the dict.

``.venv/bin/python -m bench.bench_echo --study`` reproduces the training-recipe study of
docs/methods/echo.md (not part of ``run()``: a few minutes): every recipe scored on a validation part
carved out of the training 70 % (train on its first 75 %, score the rest; 3 seeds) and, separately,
on the held-back 30 % (5 seeds), in both directions, with sensor-axis and functional-axis angles.
"""

from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path

import numpy as np

OPENSENSE_MAP = "tibia_r = 00B4227D\ntibia_l = 00B421ED\ncalcn_r = 00B421EF\ncalcn_l = 00B421E6\n"


def _median_us(fn, n: int, repeats: int = 7) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn(n)
        times.append((time.perf_counter() - t0) / n * 1e6)
    return float(np.median(times))


def _controller_latency() -> dict:
    from gaitlab import echo

    rng = np.random.default_rng(0)
    t = np.arange(3000) / 80.0
    left = 0.2 * np.sin(2 * np.pi * t / 1.1)
    right = 0.2 * np.sin(2 * np.pi * t / 1.1 - np.pi)
    X, y, _ = echo.make_windows(left, right, 40)
    model = echo.EchoMLP(echo.EchoConfig(max_epochs=2)).fit(X, y)
    ctl = echo.EchoController(model, gain=100.0, offset=10.0)
    samples = rng.normal(0, 0.2, 5000)

    def steps(n: int) -> None:
        step = ctl.step
        for v in samples[:n]:
            step(v)

    W = model.params_[0::2]
    x = np.ascontiguousarray(X[0])
    h1, h2, o = np.empty(128), np.empty(128), np.empty(1)

    def matvecs(n: int) -> None:
        for _ in range(n):
            np.dot(x, W[0], out=h1)
            np.dot(h1, W[1], out=h2)
            np.dot(h2, W[2], out=o)

    with echo.single_thread_blas():
        steps(500)  # warm up
        us = _median_us(steps, 5000)
        base = _median_us(matvecs, 5000)
    return {"value": us, "unit": "us/step", "baseline": base, "ratio": us / base,
            "note": "EchoController.step vs the bare 40x128, 128x128, 128x1 numpy mat-vecs; target <= 50 us"}


def _training_time() -> dict:
    from gaitlab import datasets
    from gaitlab.echo import single_thread_blas
    from gaitlab.stages import echo as stage

    try:
        d = datasets.path("xsens_opensense", "MT_012005D6_009-001_00B4227D.txt").parent
    except Exception as exc:  # DatasetMissing
        return {"value": None, "unit": "s", "baseline": None, "ratio": None, "note": f"skipped: {exc}"}
    with tempfile.TemporaryDirectory() as tmp:
        smap = Path(tmp) / "map.txt"
        smap.write_text(OPENSENSE_MAP)
        stage.resampled(stage.load_bilateral(d, smap), 80.0)  # warm-up: imports and file cache
        t0 = time.perf_counter()
        stage.resampled(stage.load_bilateral(d, smap), 80.0)
        prep = time.perf_counter() - t0
        with single_thread_blas():
            t0 = time.perf_counter()
            res = stage.train(d, Path(tmp) / "m", sensor_map=smap)
            total = time.perf_counter() - t0
    return {"value": total, "unit": "s", "baseline": prep, "ratio": total / prep,
            "note": f"gaitlab echo train on xsens_opensense ({res['n_train']} windows, "
                    f"{res['model'].n_epochs_} epochs) vs reading + preparing the same data; target <= 60 s"}


def run() -> dict:
    return {"echo_controller_step": _controller_latency(), "echo_train_xsens_opensense": _training_time()}


#: Speed factors of the time-warped training copies in the recipe study.
STUDY_WARP = (0.9, 0.95, 1.05, 1.1)


def study_recipes() -> dict:
    """Training recipes compared in docs/methods/echo.md (name -> EchoConfig; window 40, 2x128, dropout 0.1)."""
    from dataclasses import replace

    from gaitlab.echo import EchoConfig

    b = EchoConfig()
    return {
        "plain": b,
        "idle": replace(b, idle_deg=2.0),
        "idle+l2=30": replace(b, idle_deg=2.0, l2=30.0),
        "idle+mirror": replace(b, idle_deg=2.0, mirror=True),
        "idle+warp": replace(b, idle_deg=2.0, time_warp=STUDY_WARP),
        "idle+mirror+warp": replace(b, idle_deg=2.0, mirror=True, time_warp=STUDY_WARP),
        "idle+mirror+warp+l2=1": replace(b, idle_deg=2.0, mirror=True, time_warp=STUDY_WARP, l2=1.0),
        "idle+mirror+warp+l2=1+refit": replace(b, idle_deg=2.0, mirror=True, time_warp=STUDY_WARP, l2=1.0,
                                               refit=True),
        "idle+mirror+warp+l2=1+plateau": replace(b, idle_deg=2.0, mirror=True, time_warp=STUDY_WARP, l2=1.0,
                                                 lr_decay_patience=10),
        "idle+mirror+warp+l2=1+ens5": replace(b, idle_deg=2.0, mirror=True, time_warp=STUDY_WARP, l2=1.0,
                                              ensemble=5),
    }


def study(recipes: list[str] | None = None, principal_axes: tuple[bool, ...] = (False, True)) -> dict:
    """The recipe study on xsens_opensense: ``{axes: {recipe: {"validation": {LR, RL}, "test": {LR, RL}}}}``."""
    from gaitlab import datasets, echo
    from gaitlab.stages import echo as stage

    d = datasets.path("xsens_opensense", "MT_012005D6_009-001_00B4227D.txt").parent
    out: dict = {}
    all_recipes = study_recipes()
    with tempfile.TemporaryDirectory() as tmp:
        smap = Path(tmp) / "map.txt"
        smap.write_text(OPENSENSE_MAP)
        for principal in principal_axes:
            ang = stage.resampled(stage.load_bilateral(d, smap, principal_axes=principal), 80.0)
            n = ang["left"].size
            n_dev = int(np.floor(0.7 * n))
            key = "functional axes" if principal else "sensor axes"
            out[key] = {}
            for name in recipes or list(all_recipes):
                cfg = all_recipes[name]
                row: dict = {"validation": {}, "test": {}}
                for direction, (a, b) in (("LR", ("left", "right")), ("RL", ("right", "left"))):
                    x, y = ang[a], ang[b]
                    row["validation"][direction] = echo.score_recipe(x, y, 80.0, cfg, int(0.75 * n_dev), n_dev,
                                                                     seeds=(0, 1, 2))
                    row["test"][direction] = echo.score_recipe(x, y, 80.0, cfg, n_dev, n, seeds=(0, 1, 2, 3, 4))
                out[key][name] = row
                print(key, name, {part: {dd: round(v["ann_deg"], 2) for dd, v in r.items()} for part, r in row.items()},
                      flush=True)
    return out


if __name__ == "__main__":  # pragma: no cover
    import sys

    if "--study" in sys.argv:
        print(json.dumps(study(), indent=2, default=float))
    else:
        print(json.dumps(run(), indent=2))
