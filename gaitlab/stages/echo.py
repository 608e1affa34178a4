"""Stage ``echo``: train, evaluate and apply the echo-control ANN (files -> files).

``run(input, outdir, **options)`` — what the pipeline calls — reads the bilateral ankle-foot angles of
one or several recordings (:func:`recording_paths`: a path, a list, or a directory of OpenSim
``.mot`` / ``.sto`` files), trains one MLP on the first ``train_fraction`` of each
(:func:`gaitlab.echo.fit_recordings`), scores it and both baselines on the rest of each (and on
``evaluate_on`` recordings, over all of them), and writes into ``outdir``:

* ``echo_model.npz`` + ``echo_model.json`` — the model (:mod:`gaitlab.io.echo_model`);
* ``estimates.csv`` + ``echo_test.png`` — first recording's test part: ``time_s``, input angle, true and
  estimated contralateral angle, both baselines (rad), stiffness command (N·m/rad);
* ``echo_test_stretch.png`` — 5 s of the test part of the recording with the median ANN RMSE, true vs
  estimated with both baselines;
* ``echo_recordings.csv`` + ``.png`` (several recordings) — per-recording RMSE of the ANN and baselines;
* ``echo_learning_curve.csv`` + ``.png`` — test RMSE against the training strides (option ``learning_curve``);
* ``echo_training.png`` — training / validation loss per epoch;
* ``window_sweep.csv`` + ``echo_window_sweep.png`` — test RMSE against the window length on the same test
  targets (:func:`gaitlab.echo.window_sweep`, first recording; option ``window_sweep``);
* ``results.json`` — RMSEs, baselines, ``checks`` against AVSPA §IV.E, warnings, figures, tables
  (figures and tables in :mod:`gaitlab.report.echo_figures`).

Inputs (:func:`gaitlab.io.bilateral.load_bilateral`): OpenSim coordinates (``ankle_angle_l`` /
``ankle_angle_r``), a directory of Xsens MT Manager exports with a sensor map (``sensor_map=``), an MVNX
file, or any recording :func:`gaitlab.io.read.read_trial` reads that carries Plug-in Gait
``L/RAnkleAngles`` or knee, ankle, heel and toe markers.  All angles: ankle-foot angle, rad,
dorsiflexion +.  Settings come from a preset (:data:`gaitlab.echo.PRESETS`) unless given.
"""

from __future__ import annotations

import os
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from gaitlab import echo
from gaitlab.errors import InputError
from gaitlab.io.bilateral import SIDES, Bilateral, is_opensim_storage, load_bilateral, marker_ankle_angles
from gaitlab.io.echo_model import load_model, model_paths, save_model
from gaitlab.prosthesis import avspa
from gaitlab.report import echo_figures as figs

__all__ = ["Bilateral", "load_bilateral", "load_model", "marker_ankle_angles", "model_paths", "save_model"]

OTHER = {"left": "right", "right": "left"}


# ================================================================================== input
def resampled(bil: Bilateral, rate: float) -> dict[str, np.ndarray]:
    """Both angles (rad) resampled to ``rate`` Hz (cubic), after checking they are finite."""
    from gaitlab.signal import require_finite, resample_rate

    out = {}
    for side in SIDES:
        a = bil.angle[side]
        require_finite(a, str(bil.source), f"{side} ankle angle")
        out[side] = a if abs(rate - bil.rate) < 1e-9 else resample_rate(a, bil.rate, rate, "cubic")
    return out


# ==================================================================================== stage
#: Training-recipe options of the stage (all default to the preset's recipe).
RECIPE_OPTIONS = ("l2", "mirror", "time_warp", "idle_deg", "ensemble", "refit", "lr_decay_patience",
                  "interleaved_validation")


def _config(preset: str | None, rate: float | None, window: int | None, horizon: int | None, seed: int | None,
            input_side: str | None, max_epochs: int | None, train_fraction: float,
            recipe: dict[str, Any] | None = None) -> echo.EchoConfig:
    """The preset (:data:`gaitlab.echo.PRESETS`) with the given settings applied, validated."""
    try:
        base = echo.preset(preset)
    except ValueError as exc:
        raise InputError(None, str(exc), field="preset") from None
    recipe = dict(recipe or {})
    bad = set(recipe) - set(RECIPE_OPTIONS)
    if bad:
        raise InputError(None, f"unknown training options {sorted(bad)}; expected {list(RECIPE_OPTIONS)}",
                         field="options")
    try:
        tw = tuple(float(f) for f in recipe.get("time_warp", base.time_warp))
        rec = {"l2": float(recipe.get("l2", base.l2)), "mirror": bool(recipe.get("mirror", base.mirror)),
               "time_warp": tw, "idle_deg": float(recipe.get("idle_deg", base.idle_deg)),
               "ensemble": int(recipe.get("ensemble", base.ensemble)), "refit": bool(recipe.get("refit", base.refit)),
               "lr_decay_patience": int(recipe.get("lr_decay_patience", base.lr_decay_patience)),
               "interleaved_validation": bool(recipe.get("interleaved_validation", base.interleaved_validation))}
    except (TypeError, ValueError) as exc:
        raise InputError(None, f"training options {recipe}: {exc}; expected numbers (time_warp: a list of speed "
                         "factors)", field="options") from None
    if (rec["l2"] < 0 or rec["idle_deg"] < 0 or not 1 <= rec["ensemble"] <= 20 or rec["lr_decay_patience"] < 0
            or any(not 0.5 <= f <= 2.0 for f in tw)):
        raise InputError(None, f"training options {rec}; expected l2 >= 0, idle_deg >= 0, 1 <= ensemble <= 20, "
                         "lr_decay_patience >= 0, time_warp factors in 0.5..2", field="options")
    rate = base.rate if rate is None else rate
    window = base.window if window is None else window
    horizon = base.horizon if horizon is None else horizon
    seed = base.seed if seed is None else seed
    input_side = base.input_side if input_side is None else input_side
    max_epochs = base.max_epochs if max_epochs is None else max_epochs
    if input_side not in SIDES:
        raise InputError(None, f"input side {input_side!r}; expected 'left' or 'right'", field="side")
    if window < 2 or horizon < 0 or rate <= 0 or not 0 < train_fraction <= 1 or max_epochs < 1:
        raise InputError(None, f"window {window}, horizon {horizon}, rate {rate}, train fraction {train_fraction}, "
                         f"max epochs {max_epochs}; expected window >= 2, horizon >= 0, rate > 0, "
                         "0 < train fraction <= 1, max epochs >= 1", field="options")
    return replace(base, rate=float(rate), window=int(window), horizon=int(horizon), seed=int(seed),
                   input_side=input_side, max_epochs=int(max_epochs), **rec)


def recording_paths(input: str | os.PathLike | list | tuple) -> list[Path]:
    """The recordings named by ``input``: a path, a list of paths, or a directory holding OpenSim ``.mot`` /
    ``.sto`` files (all of them, sorted; other files there are ignored).  A directory without them (Xsens
    exports) or a ``trial.json`` folder is one recording."""
    if isinstance(input, (list, tuple)):
        if not input:
            raise InputError(None, "no recordings; expected at least one input", field="input")
        return [Path(p) for p in input]
    p = Path(input)
    if p.is_dir() and not (p / "trial.json").is_file():
        files = sorted(f for f in p.iterdir() if f.is_file() and is_opensim_storage(f))
        if files:
            return files
    return [p]


def _record(bil: Bilateral, n: int, n_train: int, train_fraction: float, principal_axes: bool,
            period_s: float) -> dict[str, Any]:
    return {"sha256": bil.sha256, "source": str(bil.source), "kind": bil.kind, "n": n, "n_train_samples": n_train,
            "train_fraction": train_fraction, "period_s": period_s, "principal_axes": bool(principal_axes)}


def _pairs(bils: list[Bilateral], cfg: echo.EchoConfig) -> list[tuple[np.ndarray, np.ndarray]]:
    angs = [resampled(b, cfg.rate) for b in bils]
    return [(a[cfg.input_side], a[OTHER[cfg.input_side]]) for a in angs]


def train(input: str | os.PathLike | list, model_path: str | os.PathLike, *, preset: str | None = None,
          sensor_map: Any = None, rate: float | None = None, window: int | None = None, horizon: int | None = None,
          train_fraction: float = echo.TRAIN_FRACTION, seed: int | None = None, input_side: str | None = None,
          max_epochs: int | None = None, progress: Any = None, principal_axes: bool = False,
          recipe: dict[str, Any] | None = None) -> dict[str, Any]:
    """Train one model on one or several recordings, write it, return the evaluation.

    Each recording's first ``train_fraction`` trains (its last ``validation_fraction`` of windows held
    back for early stopping; windows never cross a recording boundary: :func:`gaitlab.echo.fit_recordings`)
    and its rest is scored.  ``train_fraction = 1``: everything trains and the scores are those of the
    early-stopping parts (the last ``validation_fraction`` of each recording; not independent of training).
    Settings left None come from ``preset`` (:data:`gaitlab.echo.PRESETS`).  ``recipe``: training options
    of :data:`RECIPE_OPTIONS`; ``principal_axes``: functional flexion axes for Xsens input.

    Returns
    -------
    dict
        The first recording's :func:`gaitlab.echo.evaluate_split` result (plus ``bilateral``, ``x``, ``y``,
        ``split``, ``stiffness``; ``n_train`` counts the training windows of all recordings),
        ``recordings`` (every recording's result), ``pooled``
        (:func:`gaitlab.echo.pooled_scores`) and ``scored`` (``"test"`` or ``"early-stopping part"``).
    """
    cfg = _config(preset, rate, window, horizon, seed, input_side, max_epochs, train_fraction, recipe)
    bils = [load_bilateral(p, sensor_map, principal_axes=principal_axes) for p in recording_paths(input)]
    pairs = _pairs(bils, cfg)
    n_train = [int(np.floor(len(x) * train_fraction)) for x, _ in pairs]
    try:
        model, ridge, _ = echo.fit_recordings(pairs, cfg, n_train, progress)
    except ValueError as exc:
        raise InputError(bils[0].source if len(bils) == 1 else None,
                         f"{exc}; expected longer walking recordings ({', '.join(f'{len(x)}' for x, _ in pairs)} "
                         f"samples at {cfg.rate:g} Hz)") from None
    results = []
    scored = "test" if train_fraction < 1 else "early-stopping part"
    for bil, (x, y), n in zip(bils, pairs, n_train, strict=True):
        split = (echo.Split(len(x), n) if train_fraction < 1
                 else echo.Split.chronological(len(x), 1.0 - cfg.validation_fraction))
        try:
            res = echo.evaluate_split(x, y, cfg.rate, cfg, split, model=model, ridge=ridge)
        except ValueError as exc:
            raise InputError(bil.source, f"{exc}; expected a longer walking recording "
                             f"({len(x)} samples at {cfg.rate:g} Hz)") from None
        res.update(bilateral=bil, x=x, y=y, split=split, scored=scored, n_train_samples=n)
        results.append(res)
    gain, offset = avspa.default_stiffness_map(
        np.concatenate([y[:n] for (_, y), n in zip(pairs, n_train, strict=True)]))
    recs = [_record(b, len(x), n, train_fraction, principal_axes, r["period_s"])
            for b, (x, _), n, r in zip(bils, pairs, n_train, results, strict=True)]
    info: dict[str, Any] = {"training": recs[0], "stiffness": {"gain": gain, "offset": offset, "unit": "N.m/rad"}}
    if len(recs) > 1:
        info["recordings"] = recs
    save_model(model_path, model, ridge, info)
    for r in results:
        r["stiffness"] = (gain, offset)
    out = dict(results[0])
    # several recordings: n_train counts the model's training windows (all recordings), not the first's
    out.update(recordings=results, pooled=echo.pooled_scores(results), n_train=sum(r["n_train"] for r in results))
    return out


def evaluate(model_path: str | os.PathLike, input: str | os.PathLike, *, sensor_map: Any = None,
             whole: bool = False) -> dict[str, Any]:
    """Score a saved model on ``input``: the held-back part of a training recording, else all of it.

    ``whole=True`` scores every window even of a training recording (used by :func:`predict`).
    """
    model, ridge, meta = load_model(model_path)
    cfg = model.config
    bil = load_bilateral(input, sensor_map, principal_axes=bool(meta.get("training", {}).get("principal_axes", False)))
    x, y = _pairs([bil], cfg)[0]
    trained = meta.get("recordings") or [meta.get("training", {})]
    tr = next((r for r in trained if r.get("sha256") == bil.sha256 and r.get("n") == len(x)), None)
    same = tr is not None
    n_train = int(tr["n_train_samples"]) if tr is not None and not whole else 0
    if n_train >= len(x):  # trained on all of it: score the early-stopping part
        n_train = int(np.floor(len(x) * (1.0 - cfg.validation_fraction)))
    split = echo.Split(n=len(x), n_train=n_train)
    try:
        res = echo.evaluate_split(x, y, cfg.rate, cfg, split, model=model, ridge=ridge)
    except ValueError as exc:
        raise InputError(bil.source, f"{exc}; expected a longer recording") from None
    st = meta.get("stiffness", {})
    res.update(bilateral=bil, x=x, y=y, split=split, same_recording=same,
               stiffness=(float(st.get("gain", 0.0)), float(st.get("offset", 0.0))))
    return res


def summary(res: dict[str, Any]) -> dict[str, Any]:
    """The ``gaitlab echo evaluate --json`` object."""
    return {"rmse_deg": res["rmse_deg"], "rmse_pct_range": res["rmse_pct_range"],
            "baselines": {"phase_shift_rmse_deg": res["phase_shift_rmse_deg"],
                          "ridge_rmse_deg": res["ridge_rmse_deg"]},
            "n_train": res["n_train"], "n_test": res["n_test"], "rate": res["model"].config.rate}


def write_estimates(res: dict[str, Any], outdir: Path) -> tuple[Path, Path]:
    """``estimates.csv`` and ``echo_test.png`` for an evaluation result."""
    import pandas as pd

    from gaitlab.io.atomic import write_csv

    cfg = res["model"].config
    t = res["t_test"]
    gain, offset = res["stiffness"]
    k = echo.stiffness_command(res["pred"], gain, offset)
    df = pd.DataFrame({"time_s": (t + cfg.horizon) / cfg.rate, f"{cfg.input_side}_input_rad": res["x"][t],
                       f"{OTHER[cfg.input_side]}_true_rad": res["y_test"], "estimate_rad": res["pred"],
                       "phase_shift_rad": res["phase"], "ridge_rad": res["ridge_pred"],
                       "stiffness_nm_per_rad": k})
    csv = write_csv(outdir / "estimates.csv", df)
    png = figs.estimates_figure(res, outdir / "echo_test.png", k)
    return csv, png


def _row(res: dict[str, Any], role: str) -> dict[str, Any]:
    return {"recording": Path(str(res["bilateral"].source)).stem, "role": role, "n_test": res["n_test"],
            "range_deg": res["range_deg"], "ann_rmse_deg": res["rmse_deg"],
            "phase_shift_rmse_deg": res["phase_shift_rmse_deg"], "ridge_rmse_deg": res["ridge_rmse_deg"]}


def _score_unseen(paths: list[Path], model_path: Path, sensor_map: Any) -> list[dict[str, Any]]:
    out = []
    for p in paths:
        res = evaluate(model_path, p, sensor_map=sensor_map)
        if res["same_recording"]:
            raise InputError(p, "is one of the training recordings; expected an unseen recording for evaluate_on",
                             field="evaluate_on")
        out.append(res)
    return out


#: Options of :func:`run` (those of :func:`train` plus the extra analyses).
RUN_OPTIONS = frozenset({"preset", "sensor_map", "rate", "window", "horizon", "train_fraction", "seed", "input_side",
                         "max_epochs", "progress", "principal_axes", "recipe", "window_sweep", "learning_curve",
                         "evaluate_on"})


def _run_options(options: dict[str, Any]) -> tuple[tuple[int, ...], tuple[float, ...], Any]:
    """Check :func:`run`'s options; pop and return (window sweep, learning-curve fractions, evaluate_on)."""
    unknown = set(options) - RUN_OPTIONS
    if unknown:
        raise InputError(None, f"unknown echo options {sorted(unknown)}; expected {sorted(RUN_OPTIONS)}",
                         field="options")
    windows = tuple(int(w) for w in options.pop("window_sweep", echo.SWEEP_WINDOWS))
    if any(w < 2 for w in windows):
        raise InputError(None, f"window sweep {list(windows)}; expected window lengths >= 2", field="window_sweep")
    fractions = tuple(float(f) for f in options.pop("learning_curve", echo.LEARNING_FRACTIONS))
    if any(not 0 < f <= 1 for f in fractions):
        raise InputError(None, f"learning curve {list(fractions)}; expected fractions in (0, 1]",
                         field="learning_curve")
    return windows, fractions, options.pop("evaluate_on", None)


def _recording_outputs(recs: list[dict[str, Any]], rows: list[dict[str, Any]], outdir: Path,
                       figures: list[dict[str, str]], tables: list[dict[str, str]]) -> None:
    """Per-recording table + figure (several recordings) and the test stretch of the median recording."""
    if len(rows) > 1:
        figures.append({"file": figs.recordings_figure(rows, outdir / "echo_recordings.png", echo.RMSE_DEG_AVSPA).name,
                        "caption": "RMSE of the ANN and both baselines per recording (training recordings: "
                                   "their held-back part; unseen recordings: all of it)."})
        tables.append({"file": figs.recordings_table(rows, outdir / "echo_recordings.csv").name,
                       "caption": "Per-recording RMSE (deg) of the ANN, the half-stride phase shift and ridge "
                                  "regression on the same windows."})
    mid = sorted(range(len(recs)), key=lambda i: recs[i]["rmse_deg"])[len(recs) // 2]
    name = Path(str(recs[mid]["bilateral"].source)).stem
    figures.append({"file": figs.stretch_figure(recs[mid], outdir / "echo_test_stretch.png", name).name,
                    "caption": f"{figs.STRETCH_S:g} s of the held-back part of {name} (the recording "
                               "with the median ANN RMSE): true vs estimated angle with both baselines."})


def _learning_curve_outputs(recs: list[dict[str, Any]], unseen: list[dict[str, Any]], cfg: echo.EchoConfig,
                            fractions: tuple[float, ...], outdir: Path, figures: list[dict[str, str]],
                            tables: list[dict[str, str]], warnings: list[str]) -> dict[str, Any]:
    pairs = [(r["x"], r["y"]) for r in recs]
    tests = [(r["x"], r["y"], r["split"]) for r in recs] + [(u["x"], u["y"], u["split"]) for u in unseen]
    try:
        curve = echo.learning_curve(pairs, cfg, [r["n_train_samples"] for r in recs], tests, fractions)
    except ValueError as exc:
        warnings.append(f"learning curve skipped: {exc}")
        return {}
    figures.append({"file": figs.learning_curve_figure(curve, outdir / "echo_learning_curve.png").name,
                    "caption": "Learning curve: pooled test RMSE against the training strides (first "
                               "part of every training recording; same test windows)."})
    tables.append({"file": figs.learning_curve_table(curve, outdir / "echo_learning_curve.csv").name,
                   "caption": "Learning curve: pooled test RMSE (deg) per amount of training data."})
    return curve


def _sweep_outputs(res: dict[str, Any], cfg: echo.EchoConfig, windows: tuple[int, ...], outdir: Path,
                   figures: list[dict[str, str]], tables: list[dict[str, str]], warnings: list[str]) -> dict[str, Any]:
    try:
        sweep = echo.window_sweep(res["x"], res["y"], cfg.rate, cfg, res["split"], windows, seeds=(cfg.seed,))
    except ValueError as exc:
        warnings.append(f"window sweep skipped: {exc}")
        return {}
    warnings += echo.sweep_warnings(sweep, cfg.window)
    figures.append({"file": figs.sweep_figure(sweep, outdir / "echo_window_sweep.png", cfg.window).name,
                    "caption": "Test RMSE of the ANN, ridge regression and the half-stride phase shift "
                               "against the window length, on the same test targets."})
    tables.append({"file": figs.sweep_table(sweep, outdir).name,
                   "caption": "Window-length sweep: test RMSE (deg) per window (samples, s)."})
    return sweep


def run(input: Path | list, outdir: Path, **options: Any) -> dict[str, Any]:
    """Train + evaluate + learning curve + window sweep + figures; write ``outdir/results.json``.

    ``input``: one recording, a list of them, or a directory of OpenSim ``.mot`` / ``.sto`` files
    (:func:`recording_paths`); one model is trained on all of them (:func:`train`).

    Options: ``preset`` (:data:`gaitlab.echo.DEFAULT_PRESET`), ``sensor_map``, ``rate``, ``window``,
    ``horizon``, ``seed``, ``input_side``, ``max_epochs`` (None: the preset's), ``train_fraction``
    (:data:`gaitlab.echo.TRAIN_FRACTION`), ``progress``, ``principal_axes`` (False), ``recipe`` (dict of
    :data:`RECIPE_OPTIONS`), ``evaluate_on`` (unseen recordings scored over all of their length: a path, a
    list or a directory), ``learning_curve`` (fractions of the training parts,
    :data:`gaitlab.echo.LEARNING_FRACTIONS`; empty to skip), ``window_sweep`` (window lengths, default
    :data:`gaitlab.echo.SWEEP_WINDOWS`, on the first recording; empty to skip).
    """
    from gaitlab.io.atomic import write_json

    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    windows, fractions, unseen_in = _run_options(options)
    res = train(input, outdir / "echo_model", **options)
    model, bil, recs = res["model"], res["bilateral"], res["recordings"]
    cfg = model.config
    unseen = _score_unseen(recording_paths(unseen_in), outdir / "echo_model", options.get("sensor_map")) \
        if unseen_in else []
    csv, png = write_estimates(res, outdir)
    png_train = figs.training_figure(model, outdir / "echo_training.png")
    warnings = echo.result_warnings(res)
    rows = [_row(r, r["scored"]) for r in recs] + [_row(r, "unseen, whole") for r in unseen]
    figures: list[dict[str, str]] = [
        {"file": png.name, "caption": "Held-back test part: true vs ANN-estimated contralateral ankle-foot angle "
                                      "with both baselines, and the stiffness command."},
        {"file": png_train.name, "caption": "Training and validation loss per epoch (early stopping)."}]
    tables: list[dict[str, str]] = [
        {"file": csv.name, "caption": "Test-part estimates (rad) and stiffness command (N·m/rad)."}]
    _recording_outputs(recs, rows, outdir, figures, tables)
    tested = res["scored"] == "test"
    curve = _learning_curve_outputs(recs, unseen, cfg, fractions, outdir, figures, tables, warnings) \
        if fractions and tested else {}
    sweep = _sweep_outputs(res, cfg, windows, outdir, figures, tables, warnings) if windows and tested else {}
    out = {
        "stage": "echo", "input": str(bil.source), "input_kind": bil.kind, "input_sha256": bil.sha256,
        **summary(res), "range_deg": res["range_deg"], "period_s": res["period_s"],
        "ridge_alpha": res["ridge"].alpha_, "best_epoch": model.best_epoch_, "n_epochs": model.n_epochs_,
        "config": cfg.to_dict(), "stiffness": {"gain": res["stiffness"][0], "offset": res["stiffness"][1],
                                               "unit": "N.m/rad"},
        "model": {"npz": "echo_model.npz", "json": "echo_model.json"},
        "notes": bil.notes, "checks": echo.checks(res), "baseline_checks": echo.baseline_checks(res),
        "warnings": warnings,
        "window_sweep": sweep, "principal_axes": bool(options.get("principal_axes", False)),
        "figures": figures, "tables": tables,
    }
    if len(rows) > 1:
        out["recordings"] = rows
        out["pooled"] = res["pooled"]
        if unseen:
            out["unseen_pooled"] = echo.pooled_scores(unseen)
    if curve:
        out["learning_curve"] = curve["rows"]
    write_json(outdir / "results.json", out)
    return out


def predict(model_path: str | os.PathLike, input: str | os.PathLike, outdir: str | os.PathLike, *,
            sensor_map: Any = None) -> dict[str, Any]:
    """Apply a saved model: ``estimates.csv`` + ``echo_test.png`` + ``results.json`` in ``outdir``."""
    from gaitlab.io.atomic import write_json

    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    res = evaluate(model_path, input, sensor_map=sensor_map, whole=True)
    csv, png = write_estimates(res, outdir)
    out = {"stage": "echo-predict", "input": str(res["bilateral"].source), "same_recording": res["same_recording"],
           **summary(res), "checks": [], "warnings": [],
           "figures": [{"file": png.name, "caption": "True vs estimated contralateral angle, stiffness command."}],
           "tables": [{"file": csv.name, "caption": "Estimates (rad) and stiffness command (N·m/rad)."}]}
    write_json(outdir / "results.json", out)
    return out
