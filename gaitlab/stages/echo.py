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
from pathlib import Path
from typing import Any

import numpy as np

from gaitlab import echo
from gaitlab.echo_settings import RECIPE_OPTIONS, RUN_OPTIONS, run_options, stage_config
from gaitlab.errors import InputError
from gaitlab.io.bilateral import Bilateral, load_bilateral, marker_ankle_angles
from gaitlab.io.echo_model import load_model, model_paths, save_model
from gaitlab.io.echo_recordings import angle_pairs, recording_paths, resampled, training_record
from gaitlab.prosthesis import avspa
from gaitlab.report import echo_figures as figs
from gaitlab.results import OMIT
from gaitlab.results.echo import EchoPredictResult, EchoResult, evaluation_summary, recording_row

__all__ = ["RECIPE_OPTIONS", "RUN_OPTIONS", "Bilateral", "EchoResult", "evaluate", "load_bilateral", "load_model",
           "marker_ankle_angles", "model_paths", "predict", "recording_paths", "resampled", "run", "save_model",
           "summary", "train", "write_estimates"]

#: ``gaitlab echo evaluate --json`` object of one evaluation (:func:`gaitlab.results.echo.evaluation_summary`).
summary = evaluation_summary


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
    cfg = stage_config(preset, rate, window, horizon, seed, input_side, max_epochs, train_fraction, recipe)
    bils = [load_bilateral(p, sensor_map, principal_axes=principal_axes) for p in recording_paths(input)]
    pairs = angle_pairs(bils, cfg)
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
    recs = [training_record(b, len(x), n, train_fraction, principal_axes, r["period_s"])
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
    x, y = angle_pairs([bil], cfg)[0]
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


def write_estimates(res: dict[str, Any], outdir: Path) -> tuple[Path, Path]:
    """``estimates.csv`` and ``echo_test.png`` of an evaluation (:func:`evaluate`, :func:`train`).

    Parameters
    ----------
    res
        The evaluation (with ``model``, ``x``, ``stiffness``).
    outdir
        Folder written into.
    """
    k = echo.stiffness_command(res["pred"], *res["stiffness"])
    csv = figs.estimates_table(res, outdir / "estimates.csv", k)
    return csv, figs.estimates_figure(res, outdir / "echo_test.png", k)


def _score_unseen(paths: list[Path], model_path: Path, sensor_map: Any) -> list[dict[str, Any]]:
    out = []
    for p in paths:
        res = evaluate(model_path, p, sensor_map=sensor_map)
        if res["same_recording"]:
            raise InputError(p, "is one of the training recordings; expected an unseen recording for evaluate_on",
                             field="evaluate_on")
        out.append(res)
    return out


def _learning_curve(recs: list[dict[str, Any]], unseen: list[dict[str, Any]], cfg: echo.EchoConfig,
                    fractions: tuple[float, ...], warnings: list[str]) -> dict[str, Any]:
    pairs = [(r["x"], r["y"]) for r in recs]
    tests = [(r["x"], r["y"], r["split"]) for r in recs] + [(u["x"], u["y"], u["split"]) for u in unseen]
    try:
        return echo.learning_curve(pairs, cfg, [r["n_train_samples"] for r in recs], tests, fractions)
    except ValueError as exc:
        warnings.append(f"learning curve skipped: {exc}")
        return {}


def _window_sweep(res: dict[str, Any], cfg: echo.EchoConfig, windows: tuple[int, ...],
                  warnings: list[str]) -> dict[str, Any]:
    try:
        sweep = echo.window_sweep(res["x"], res["y"], cfg.rate, cfg, res["split"], windows, seeds=(cfg.seed,))
    except ValueError as exc:
        warnings.append(f"window sweep skipped: {exc}")
        return {}
    warnings += echo.sweep_warnings(sweep, cfg.window)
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
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    windows, fractions, unseen_in = run_options(options)
    res = train(input, outdir / "echo_model", **options)
    model, bil, recs = res["model"], res["bilateral"], res["recordings"]
    cfg = model.config
    unseen = _score_unseen(recording_paths(unseen_in), outdir / "echo_model", options.get("sensor_map")) \
        if unseen_in else []
    csv, png = write_estimates(res, outdir)
    png_train = figs.training_figure(model, outdir / "echo_training.png")
    warnings = echo.result_warnings(res)
    rows = [recording_row(r, r["scored"]) for r in recs] + [recording_row(r, "unseen, whole") for r in unseen]
    figures: list[dict[str, str]] = [
        {"file": png.name, "caption": "Held-back test part: true vs ANN-estimated contralateral ankle-foot angle "
                                      "with both baselines, and the stiffness command."},
        {"file": png_train.name, "caption": "Training and validation loss per epoch (early stopping)."}]
    tables: list[dict[str, str]] = [
        {"file": csv.name, "caption": "Test-part estimates (rad) and stiffness command (N·m/rad)."}]
    f, t = figs.recording_outputs(recs, rows, outdir, echo.RMSE_DEG_AVSPA)
    figures, tables = figures + f, tables + t
    tested = res["scored"] == "test"
    curve = _learning_curve(recs, unseen, cfg, fractions, warnings) if fractions and tested else {}
    if curve:
        figures += figs.entries(figs.learning_curve_figure(curve, outdir / "echo_learning_curve.png"))
        tables += figs.entries(figs.learning_curve_table(curve, outdir / "echo_learning_curve.csv"))
    sweep = _window_sweep(res, cfg, windows, warnings) if windows and tested else {}
    if sweep:
        figures += figs.entries(figs.sweep_figure(sweep, outdir / "echo_window_sweep.png", cfg.window))
        tables += figs.entries(figs.sweep_table(sweep, outdir))
    several = len(rows) > 1
    result = EchoResult(
        input=str(bil.source), config=cfg.to_dict(), principal_axes=bool(options.get("principal_axes", False)),
        input_kind_=bil.kind, input_sha256_=bil.sha256, **{f"{k}_": v for k, v in summary(res).items()},
        range_deg_=res["range_deg"], period_s_=res["period_s"], ridge_alpha_=res["ridge"].alpha_,
        best_epoch_=model.best_epoch_, n_epochs_=model.n_epochs_,
        stiffness_={"gain": res["stiffness"][0], "offset": res["stiffness"][1], "unit": "N.m/rad"},
        model_={"npz": "echo_model.npz", "json": "echo_model.json"}, notes_=bil.notes, checks_=echo.checks(res),
        baseline_checks_=echo.baseline_checks(res), warnings_=warnings, window_sweep_=sweep, figures_=figures,
        tables_=tables, recordings_=rows if several else OMIT, pooled_=res["pooled"] if several else OMIT,
        unseen_pooled_=echo.pooled_scores(unseen) if several and unseen else OMIT,
        learning_curve_=curve["rows"] if curve else OMIT)
    return result.write_dict(outdir / "results.json")


def predict(model_path: str | os.PathLike, input: str | os.PathLike, outdir: str | os.PathLike, *,
            sensor_map: Any = None) -> dict[str, Any]:
    """Apply a saved model: ``estimates.csv`` + ``echo_test.png`` + ``results.json``
    (:class:`gaitlab.results.echo.EchoPredictResult`) in ``outdir``."""
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    res = evaluate(model_path, input, sensor_map=sensor_map, whole=True)
    csv, png = write_estimates(res, outdir)
    out = EchoPredictResult(
        input=str(res["bilateral"].source), same_recording_=res["same_recording"],
        **{f"{k}_": v for k, v in summary(res).items()},
        figures_=[{"file": png.name, "caption": "True vs estimated contralateral angle, stiffness command."}],
        tables_=[{"file": csv.name, "caption": "Estimates (rad) and stiffness command (N·m/rad)."}])
    return out.write_dict(outdir / "results.json")
