"""Inverse-dynamics speed (issue 3 §3, §9): the id stage's computation in µs per frame.

Input: a long synthetic walk (``gaitlab.synth.walk``, 450 strides at 100 Hz, ~50 000 frames, both
legs, one force plate per foot), held in memory.  Measured on one core, best of 5:

* ``id_compute`` — what the stage computes from raw markers and plates: marker filtering
  (Butterworth, fixed 6 Hz cutoff) and differentiation, segment geometry, model build, joint
  coordinates, plate -> foot assignment, load filtering, batched ID and powers — no file I/O;
  target <= 3 µs/frame.  Baselines: the bare ``pinocchio.rneaInParallel`` batch (1 thread) on the
  same coordinates, the numpy Newton–Euler solver of the tests, and the per-frame Python loop
  (``pinocchio.rnea`` with fext per frame) the issue measured at 51-55 µs/frame.
* ``id_compute_residual_cutoff`` — the same with the cutoff chosen by residual analysis (the
  default when ``--cutoff`` is not given).
* ``id_stage_files`` — the whole ``gaitlab.stages.id.run`` on a C3D of a 68-stride walk as called by default
  (read, compute, write joints.csv / events.csv / results.json; no figures), per frame, against ezc3d's parse
  plus the computation (issue 16: <= 2x), split into reading the C3D (vs ezc3d with plates, <= 1.3x, and vs
  the bare parse) and writing (the remainder after reading and computing in the same call, vs that computation,
  <= 1x); all
  interleaved in one loop so that a value and its baseline see the same machine state.  Each call writes into a
  new folder (as batch runs and pipeline stages do); rewriting an earlier run's files in place and
  ``centres=True`` (centres.csv, on request) are timed beside it.
* OpenSim's InverseDynamicsSolver on gait10dof18musc is compared in :mod:`bench.bench_opensim`.
"""

from __future__ import annotations

import itertools
import sys
import tempfile
from pathlib import Path

from bench.timing import best, best_interleaved

N_STRIDES = 450
#: Strides of the walk the whole-stage (files) measurement writes as C3D: ~7,600 frames, ~95 m of progression.
FILE_STRIDES = 68
LOOP_FRAMES = 5000


def _stage_split(p: Path, out: Path, log: list[tuple[float, float, float]], **kw) -> None:
    """One ``gaitlab.stages.id.run`` call; appends its (total, reading, computing) wall time, s, to ``log``: the
    writing of that very call is the rest (subtracting the separate best reading and computing from the best
    total would charge the reading child process's scheduling noise to the writing)."""
    import time

    import gaitlab.stages.id as sid

    spent = {"read_trial": 0.0, "compute": 0.0}
    orig = {k: getattr(sid, k) for k in spent}

    def timed(name: str):
        def call(*a, **k):
            t0 = time.perf_counter()
            try:
                return orig[name](*a, **k)
            finally:
                spent[name] += time.perf_counter() - t0
        return call

    for k in spent:
        setattr(sid, k, timed(k))
    try:
        t0 = time.perf_counter()
        sid.run(p, out, **kw)
        # a stage that stopped calling these two by these names would time everything as writing
        assert spent["read_trial"] > 0 and spent["compute"] > 0, f"stages.id.run did not call {sorted(spent)}"
        log.append((time.perf_counter() - t0, spent["read_trial"], spent["compute"]))
    finally:
        for k, f in orig.items():
            setattr(sid, k, f)


def _compute(trial, cutoff: float | None) -> dict:
    """The id stage's computation (:func:`gaitlab.dynamics.compute`, gaitlab preset) on an in-memory trial."""
    from gaitlab.dynamics import compute
    from gaitlab.model.presets import PRESETS

    res = compute(trial, PRESETS["gaitlab"], cutoff, float(trial.subject.mass)).result
    return {"moment": res.moment, "power": res.power}


PIG_TILES = 100


def _pig_route() -> dict:
    """The Plug-in Gait route's computation (marker kinematics with sliding hip / knee / ankle, plates at 1 kHz
    averaged to the point rate, batched ID) on PiG_Motion3_FF repeated PIG_TILES times, vs its bare RNEA."""
    import dataclasses

    import numpy as np

    from gaitlab import datasets
    from gaitlab.dynamics import compute, rnea_batch
    from gaitlab.errors import DatasetMissing
    from gaitlab.io.read import read_trial
    from gaitlab.model.presets import PRESETS

    entry = {"unit": "us/frame"}
    try:
        path = datasets.path("btkdata", "PiG/PiG_Motion3_FF.c3d")
    except DatasetMissing as exc:
        return entry | {"value": None, "baseline": None, "ratio": None, "note": f"skipped: {exc}"}
    tr = read_trial(path)

    def tile(a: np.ndarray) -> np.ndarray:
        return np.concatenate([a] * PIG_TILES, axis=0)

    plates = [dataclasses.replace(p, **{k: tile(getattr(p, k)) for k in ("force", "cop", "free_moment")})
              for p in tr.force_plates]
    big = tr.with_(markers={k: tile(v) for k, v in tr.markers.items()}, force_plates=plates, events=[],
                   analogs={k: tile(v) for k, v in tr.analogs.items()},
                   model_outputs={k: tile(v) for k, v in tr.model_outputs.items()})
    state: dict = {}

    def route() -> None:
        comp = compute(big, PRESETS["gaitlab"], 6.0, float(tr.subject.mass))
        _ = comp.result.moment, comp.result.power
        state.update(model=comp.model, res=comp.result)

    route()
    res = state["res"]
    times = best_interleaved({"route": route, "rnea": lambda: rnea_batch(state["model"], res.q, res.qd, res.qdd)})
    n = res.q.shape[0]
    return entry | {"value": times["route"] * 1e6 / n, "baseline": times["rnea"] * 1e6 / n,
                    "ratio": times["route"] / times["rnea"],
                    "note": f"Plug-in Gait route (PiG_Motion3_FF x {PIG_TILES}: {n} frames, 1 kHz plates, "
                            f"nq {state['model'].nq} with sliding hip / knee / ankle, fixed 6 Hz cutoff) vs its bare "
                            f"rneaInParallel; 1 core"}


def run() -> dict:
    from gaitlab import synth
    from gaitlab.dynamics import rnea_batch, rnea_loop

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    from newton_euler import newton_euler

    w = synth.walk(n_strides=N_STRIDES)
    trial = w.to_trial("per_foot")
    n = w.time.size
    us = 1e6 / n

    times = best_interleaved({
        "stage": lambda: _compute(trial, 6.0),
        "rnea": lambda: rnea_batch(w.model, w.q, w.qd, w.qdd),
        "ne": lambda: newton_euler(w.model, w.q, w.qd, w.qdd, w.loads),
        "stage_ra": lambda: _compute(trial, None),
    })
    t_stage, t_rnea, t_ne, t_stage_ra = times["stage"], times["rnea"], times["ne"], times["stage_ra"]
    m = LOOP_FRAMES
    sub = {s: type(ld)(ld.force[:m], ld.moment[:m]) for s, ld in w.loads.items()}
    t_loop = best(lambda: rnea_loop(w.model, w.q[:m], w.qd[:m], w.qdd[:m], sub), repeats=1) / m * n

    # whole stage with files, on the longest walk a C3D here holds (<= 100 m of progression for the reader's
    # coordinate check, <= 255 events: written without them -- the stage finds contacts on the plates)
    import ezc3d

    from gaitlab.io.c3d import write_c3d
    from gaitlab.io.read import read_trial
    from gaitlab.stages.id import run as stage_run

    ws = synth.walk(n_strides=FILE_STRIDES)
    trial_s = ws.to_trial("per_foot")
    with tempfile.TemporaryDirectory() as tmp:
        p = write_c3d(trial_s.with_(events=[]), Path(tmp) / "walk.c3d")
        size_mb = p.stat().st_size / 1e6
        split: list[tuple[float, float, float]] = []
        fresh = itertools.count()  # a new output folder per call, as batch runs and pipeline stages write
        ft = best_interleaved({
            "files": lambda: _stage_split(p, Path(tmp) / f"out{next(fresh)}", split, cutoff=6.0, figures=False),
            "files_centres": lambda: stage_run(p, Path(tmp) / f"out{next(fresh)}", cutoff=6.0, figures=False,
                                               centres=True),
            "files_rewrite": lambda: stage_run(p, Path(tmp) / "out_again", cutoff=6.0, figures=False),
            "read": lambda: read_trial(p),
            "ezc3d": lambda: ezc3d.c3d(str(p)),
            "ezc3d_plates": lambda: ezc3d.c3d(str(p), extract_forceplat_data=True),
            "compute": lambda: _compute(trial_s, 6.0),
        }, repeats=5)
    t_files, t_read, t_ezc3d, t_ezc3d_pl, t_compute_s = (ft[k] for k in ("files", "read", "ezc3d", "ezc3d_plates",
                                                                          "compute"))
    ns = ws.time.size
    t_files_us = t_files * 1e6 / ns
    t_write_in = min(total - rd - cp for total, rd, cp in split)  # the writing of each call, best of them
    t_compute_in = min(cp for _, _, cp in split)

    note = f"{n} frames, 2 legs, synthetic walk; 1 core"
    return {
        "id_compute_pig_route_us_per_frame": _pig_route(),
        "id_compute_us_per_frame": {
            "value": t_stage * us, "unit": "us/frame", "baseline": t_rnea * us, "ratio": t_stage / t_rnea,
            "note": f"stage computation (filter 6 Hz, derivatives, model, assignment, ID, power) vs bare "
                    f"pinocchio.rneaInParallel batch (1 thread); target <= 3 us/frame; {note}"},
        "id_compute_vs_numpy_newton_euler": {
            "value": t_stage * us, "unit": "us/frame", "baseline": t_ne * us, "ratio": t_stage / t_ne,
            "note": f"stage computation vs the vectorised numpy Newton-Euler solver (tests/newton_euler.py, "
                    f"kinematics given); {note}"},
        "id_compute_vs_python_loop": {
            "value": t_stage * us, "unit": "us/frame", "baseline": t_loop * us, "ratio": t_stage / t_loop,
            "note": f"stage computation vs per-frame pinocchio.rnea with fext (measured on {m} frames); {note}"},
        "id_compute_residual_cutoff_us_per_frame": {
            "value": t_stage_ra * us, "unit": "us/frame", "baseline": t_stage * us, "ratio": t_stage_ra / t_stage,
            "note": f"stage computation with the cutoff chosen by residual analysis (60 trial cutoffs) vs fixed "
                    f"cutoff; {note}"},
        "id_stage_files_us_per_frame": {
            "value": t_files_us, "unit": "us/frame", "baseline": t_compute_s * 1e6 / ns,
            "ratio": t_files / t_compute_s,
            "note": f"gaitlab.stages.id.run on a C3D ({ns} frames, {FILE_STRIDES} strides, 2 plates, "
                    f"{size_mb:.1f} MB): read + compute + write joints.csv / events.csv / results.json (the "
                    f"default: no figures, no centres.csv; into a new folder) vs the in-memory computation on the "
                    f"same walk"},
        "id_stage_files_rewrite_us_per_frame": {
            "value": ft["files_rewrite"] * 1e6 / ns, "unit": "us/frame", "baseline": t_files_us,
            "ratio": ft["files_rewrite"] / t_files,
            "note": "the same call rewriting the files of an earlier run in place vs into a new folder: each atomic "
                    "rename over an existing file makes ext4 write the new file back first (auto_da_alloc)"},
        "id_stage_files_with_centres_us_per_frame": {
            "value": ft["files_centres"] * 1e6 / ns, "unit": "us/frame", "baseline": t_files_us,
            "ratio": ft["files_centres"] / t_files,
            "note": "the same stage with centres=True (centres.csv, 31 columns, on request: gaitlab id --centres) vs "
                    "the default call"},
        "id_stage_files_vs_ezc3d_plus_compute": {
            "value": t_files_us, "unit": "us/frame", "baseline": (t_ezc3d + t_compute_s) * 1e6 / ns,
            "ratio": t_files / (t_ezc3d + t_compute_s),
            "note": "the whole id stage on the C3D vs ezc3d.c3d() parsing it plus the in-memory computation "
                    "(issue 16 target <= 2); interleaved best of 5"},
        "id_stage_read_c3d_us_per_frame": {
            "value": t_read * 1e6 / ns, "unit": "us/frame", "baseline": t_ezc3d_pl * 1e6 / ns,
            "ratio": t_read / t_ezc3d_pl,
            "note": "of which reading the C3D (guarded child process, ezc3d parse, force plates, checks, lab frame) vs "
                    "ezc3d.c3d(extract_forceplat_data=True) in this process (issue 16 target <= 1.3)"},
        "id_stage_read_c3d_vs_ezc3d_parse": {
            "value": t_read * 1e6 / ns, "unit": "us/frame", "baseline": t_ezc3d * 1e6 / ns, "ratio": t_read / t_ezc3d,
            "note": "the same read vs ezc3d.c3d() parsing alone (no plates) in this process"},
        "id_stage_writing_us_per_frame": {
            "value": t_write_in * 1e6 / ns, "unit": "us/frame", "baseline": t_compute_in * 1e6 / ns,
            "ratio": t_write_in / t_compute_in,
            "note": "of which everything but reading and computing: per-stride summaries, work per phase, CSV (26 "
                    "columns of %.9g text per frame, gaitlab.io.csvformat), events.csv, lab checks and results.json, "
                    "vs the computation, both timed inside the same stage calls (best of 5; issue 16 target <= 1)"},
    }


if __name__ == "__main__":  # pragma: no cover
    import json

    print(json.dumps(run(), indent=2))
