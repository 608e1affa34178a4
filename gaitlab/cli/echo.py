"""``gaitlab echo``: train, evaluate and apply the echo-control ANN (AVSPA §III.C.2.2).

Thin over :mod:`gaitlab.stages.echo`; numpy and matplotlib are imported inside the commands.
Inputs: OpenSim ``.mot`` / ``.sto`` coordinates (``ankle_angle_l`` / ``ankle_angle_r``), Xsens MT
Manager export folders (``--sensor-map``), MVNX and C3D recordings.  The shared vocabulary of
:mod:`gaitlab.cli.options`: ``-o, --out`` (the old ``--output`` / ``--outdir`` still work, with a
deprecation note) and ``--side left|right`` (the input side; the old ``--input-side`` still works).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import click

from gaitlab.cli.options import deprecated, out_option, side_option

_SENSOR_MAP = click.option("--sensor-map", type=click.Path(dir_okay=False, path_type=Path), default=None,
                           help="Sensor map for a directory of MT Manager exports (lines 'shank_r = 00B4227D').")
#: Help of --preset; the names are checked against gaitlab.echo.PRESETS by tests/test_echo_opensim.py
#: (importing gaitlab.echo here would load numpy for `gaitlab --help`).
_PRESET_HELP = ("Named estimator settings: avspa (the paper's: 40-sample window) or treadmill (50 samples, "
                "mirrored training windows, mean of 3 seeds, the default, measured best; docs/methods/echo.md).")


def _old_input_side(ctx: click.Context, param: click.Parameter, value: Any) -> Any:
    """``--input-side`` (the old name of ``--side``): the shared deprecation note, value passed on."""
    if value is not None:
        deprecated("--input-side", "--side")
    return value


def _quiet() -> bool:
    ctx = click.get_current_context(silent=True)
    root = ctx.find_root() if ctx else None
    return bool(root and isinstance(root.obj, dict) and root.obj.get("quiet")) or not sys.stderr.isatty()


def _preset_names() -> list[str]:
    from gaitlab.echo import PRESETS

    return sorted(PRESETS)


@click.group(name="echo")
def echo() -> None:
    """Echo-control ANN: estimate the contralateral ankle-foot angle from the intact side."""


@echo.command()
@click.argument("inputs", nargs=-1, required=True, type=click.Path(exists=False, path_type=Path))
@out_option(help="Model path (writes MODEL.npz and MODEL.json).", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--preset", default=None, help=_PRESET_HELP)
@click.option("--rate", type=float, default=None, help="Resampling rate, Hz [preset].")
@click.option("--window", type=int, default=None, help="Window length, samples [preset].")
@click.option("--horizon", type=int, default=None, help="Predict this many samples ahead [preset: 0].")
@click.option("--train-fraction", type=float, default=None,
              help="Chronological training part of each recording [0.7]; 1 trains on all of it.")
@click.option("--seed", type=int, default=None, help="Seed (init, shuffling, dropout) [preset: 0].")
@side_option(help="Input (intact) side [left].")
@click.option("--input-side", "side_old", type=click.Choice(["left", "right"]), default=None, hidden=True,
              callback=_old_input_side)
@click.option("--max-epochs", type=int, default=None, help="At most this many epochs [preset: 400].")
@_SENSOR_MAP
@click.option("--json", "as_json", is_flag=True, help="Print the evaluation as JSON.")
def train(inputs: tuple[Path, ...], out: Path, preset: str | None,
          rate: float | None, window: int | None, horizon: int | None, train_fraction: float | None,
          seed: int | None, side: str | None, side_old: str | None, max_epochs: int | None,
          sensor_map: Path | None, as_json: bool) -> None:
    """Train one model on INPUTS (first part of each) and score the held-back rest of each."""
    from gaitlab import echo as est
    from gaitlab.io.atomic import to_json
    from gaitlab.stages import echo as stage

    ctx = click.get_current_context()
    model_path = out
    if side is not None and side_old is not None and side != side_old:
        raise click.UsageError(f"--side {side} and --input-side {side_old} disagree", ctx)
    side = side or side_old
    if preset is not None and preset not in est.PRESETS:
        raise click.BadParameter(f"{preset!r}; expected one of {_preset_names()}", ctx, param_hint="'--preset'")
    cfg = est.preset(preset)
    epochs = cfg.max_epochs if max_epochs is None else max_epochs
    quiet = _quiet()
    # no ETA: early stopping usually ends training long before max_epochs
    with click.progressbar(length=epochs, label="training (epochs, early stopping)", file=sys.stderr,
                           hidden=quiet, show_eta=False, show_pos=True) as bar:
        state = {"done": 0}

        def progress(epoch: int, total: int) -> None:
            bar.update(epoch - state["done"])
            state["done"] = epoch

        res = stage.train(list(inputs), model_path, preset=preset, sensor_map=sensor_map, rate=rate, window=window,
                          horizon=horizon, train_fraction=est.TRAIN_FRACTION if train_fraction is None else
                          train_fraction, seed=seed, input_side=side, max_epochs=max_epochs, progress=progress)
        bar.update(epochs - state["done"])
    summ = stage.summary(res)
    summ["scored"] = res["scored"]
    if len(res["recordings"]) > 1:
        summ["recordings"] = [dict(stage.summary(r), input=str(r["bilateral"].source)) for r in res["recordings"]]
        summ["pooled"] = res["pooled"]
    for w in est.result_warnings(res):
        click.echo(f"gaitlab: warning: {w}", err=True)
    if as_json:
        click.echo(to_json(summ), nl=False)
        return
    npz, _ = stage.model_paths(model_path)
    m = res["model"]
    click.echo(f"model: {npz} (+ .json); preset {preset or est.DEFAULT_PRESET}, window {m.config.window} at "
               f"{m.config.rate:g} Hz, input {m.config.input_side}; epochs {m.n_epochs_} (kept {m.best_epoch_})")
    for r in res["recordings"]:
        click.echo(f"  {r['bilateral'].source.name} [{r['bilateral'].kind}] {r['scored']}: " + _line(stage.summary(r)))
    if len(res["recordings"]) > 1:
        p = res["pooled"]
        click.echo(f"  pooled: RMSE {p['rmse_deg']:.2f} deg (median of recordings {p['median_rmse_deg']:.2f}); "
                   f"phase shift {p['phase_shift_rmse_deg']:.2f} deg, ridge {p['ridge_rmse_deg']:.2f} deg")


def _line(out: dict[str, Any]) -> str:
    return (f"RMSE {out['rmse_deg']:.2f} deg ({out['rmse_pct_range']:.1f} % of range) on {out['n_test']} windows; "
            f"phase shift {out['baselines']['phase_shift_rmse_deg']:.2f} deg, "
            f"ridge {out['baselines']['ridge_rmse_deg']:.2f} deg")


@echo.command()
@click.argument("model", type=click.Path(path_type=Path))
@click.argument("inputs", nargs=-1, required=True, type=click.Path(exists=False, path_type=Path))
@_SENSOR_MAP
@click.option("--json", "as_json", is_flag=True, help="Print the result as JSON.")
def evaluate(model: Path, inputs: tuple[Path, ...], sensor_map: Path | None, as_json: bool) -> None:
    """Score MODEL on INPUTS (the held-back part of a training recording, else all of it)."""
    from gaitlab import echo as est
    from gaitlab.io.atomic import to_json
    from gaitlab.stages import echo as stage

    results = [stage.evaluate(model, p, sensor_map=sensor_map) for p in inputs]
    rows = [dict(stage.summary(r), input=str(p), same_recording=r["same_recording"])
            for p, r in zip(inputs, results, strict=True)]
    if as_json:
        out: dict[str, Any] = (stage.summary(results[0]) if len(rows) == 1 else
                               {"recordings": rows, "pooled": est.pooled_scores(results)})
        click.echo(to_json(out), nl=False)
        return
    for p, row in zip(inputs, rows, strict=True):
        part = "held-back part" if row["same_recording"] else "whole recording"
        click.echo((f"{p.name} ({part}): " if len(rows) > 1 else "") + _line(row))
    if len(rows) > 1:
        pooled = est.pooled_scores(results)
        click.echo(f"pooled: RMSE {pooled['rmse_deg']:.2f} deg; phase shift {pooled['phase_shift_rmse_deg']:.2f} deg, "
                   f"ridge {pooled['ridge_rmse_deg']:.2f} deg")


@echo.command()
@click.argument("model", type=click.Path(path_type=Path))
@click.argument("input", type=click.Path(exists=False, path_type=Path))
@out_option(help="Output folder (estimates.csv, echo_test.png, results.json).",
            type=click.Path(file_okay=False, path_type=Path))
@_SENSOR_MAP
@click.option("--json", "as_json", is_flag=True, help="Print results.json.")
def predict(model: Path, input: Path, out: Path, sensor_map: Path | None, as_json: bool) -> None:
    """Estimate the contralateral angle over INPUT: estimates.csv + echo_test.png in the --out folder."""
    from gaitlab.io.atomic import to_json
    from gaitlab.stages import echo as stage

    folder = out
    res = stage.predict(model, input, folder, sensor_map=sensor_map)
    click.echo(to_json(res) if as_json else f"wrote {folder / 'estimates.csv'} and {folder / 'echo_test.png'}",
               nl=not as_json)
