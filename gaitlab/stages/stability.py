"""Stage ``stability``: Lyapunov exponents and margins of stability (stability paper, seed 003, §II.E).

``run(input, outdir, analysis="lyapunov" | "mos" | "both", lyapunov=LyapunovConfig(...), mos=MoSConfig(...))``
reads a recording (any format :func:`gaitlab.io.read.read_trial` reads), a trial directory, or a table
(CSV / text with a ``time`` column, or a bare one-column series with ``stride_samples``), computes with
:mod:`gaitlab.stability` and writes ``results.json``, CSV tables and PNG figures into ``outdir``.  The
settings may also be given as keyword options (the fields of both settings objects; the pipeline does so).

Outputs (all written atomically):

* ``results.json`` — ``lyapunov``: per signal ``{"method", "delay", "dim", "lambda_s", "lambda_s_sd",
  "lambda_l", "lambda_l_sd", "n_windows", "n_strides", "ami", "fnn", ...}`` (λ in ⟨ln d⟩ per stride);
  ``mos``: per side ``{"ml": {"mean", "sd", "n"}, "ap": {...}, "l_m"}`` (m); ``sensitivity`` (rows);
  plus ``checks``, ``warnings``, ``figures``, ``tables``, ``parameters`` (the settings objects).
* ``lyapunov_windows.csv`` (per window exponents), ``divergence.csv`` (mean curves),
  ``embedding.csv`` (AMI per lag, FNN per dimension), ``sensitivity.csv``, ``mos_steps.csv``.
* ``divergence.png``, ``embedding.png``, ``sensitivity.png``, ``mos_steps.png``.
"""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from gaitlab.errors import InputError
from gaitlab.gravity import GRAVITY
from gaitlab.io.atomic import write_csv, write_json
from gaitlab.io.stability_input import COM_SIGNALS, heel_strikes, load_input, pick_side, read_condition, signal_series
from gaitlab.report import stability_figures as figs
from gaitlab.results.stability import Section, StabilityResult
from gaitlab.stability.analysis import (
    analyse_signal,
    divergence_table,
    embedding_checks,
    normalisation_text,
    sensitivity,
    signal_summary,
)
from gaitlab.stability.config import LyapunovConfig, MoSConfig
from gaitlab.stability.mos import side_margins
from gaitlab.stability.signals import com_from_pelvis
from gaitlab.stability.stats import MIN_STRIDES_VARIABILITY, PAPER_ALPHA, stride_variability
from gaitlab.stability.tables import compare_conditions, embedding_rows, window_rows


# ------------------------------------------------------------------------------------------ lyapunov
def _default_signals(kind: str, data: Any, cfg: LyapunovConfig) -> list[str]:
    if cfg.signals:
        return list(cfg.signals)
    return list(COM_SIGNALS) if kind == "trial" else [c for c in data if c != "time"][:1]


def _strides(kind: str, data: Any, source: Path, cfg: LyapunovConfig, events: Path | None,
             sec: Section) -> tuple[np.ndarray | None, str | None, str]:
    """Heel strikes of the stride-defining foot (None with ``stride_samples``), the side, their origin."""
    if cfg.stride_samples is not None:
        return None, None, "stride_samples"
    if kind == "table" and "time" not in data:
        raise InputError(source, "table has no 'time' column; heel-strike normalisation needs times in s "
                         "(or give --stride-samples N for an already normalised series)", field="time")
    hs, origin, dropped = heel_strikes(kind, data, events, sec.warnings, cfg.events_from, source)
    side = pick_side(hs, cfg.side, source)
    heel = hs[side]
    if heel.size < 2:
        raise InputError(events or source, f"{heel.size} heel strikes of the {side} foot; the Lyapunov analysis "
                         "needs heel strikes (from the trial, --events FILE.csv, --events-from detect) or "
                         "--stride-samples N" + (f" ({dropped})" if dropped else ""), field="heel_strikes")
    if heel.size >= 3:
        sec.values["stride_variability"] = stride_variability(heel, MIN_STRIDES_VARIABILITY)
    if heel.size - 1 < MIN_STRIDES_VARIABILITY:
        sec.warnings.append(f"{heel.size - 1} strides (< {MIN_STRIDES_VARIABILITY}): no DFA / sample entropy "
                               "of stride intervals")
    return heel, side, origin


def _lyapunov(kind: str, data: Any, source: Path, outdir: Path, cfg: LyapunovConfig, events: Path | None,
              figures: bool) -> Section:
    """Read the signals, analyse each, write the tables and figures; the ``lyapunov`` part of results.json."""
    sec = Section()
    heel, side, origin = _strides(kind, data, source, cfg, events, sec)
    out, rows, analyses, sens_rows, emb_rows = {}, [], {}, [], []
    for name in _default_signals(kind, data, cfg):
        try:
            t, x, unit = signal_series(kind, data, name, source)
            a = analyse_signal(t, x, heel, cfg, name)
            if cfg.sensitivity:
                sens_rows += sensitivity(t, x, heel, cfg, a.delay_, a.dim_, name)
        except InputError as exc:
            raise InputError(source, exc.message, field=name if exc.field in (None, name) else f"{name}.{exc.field}"
                             ) from None
        sec.warnings += a.notes_
        if any(a.dropped_edge_strides_):
            sec.warnings.append(f"{name}: {a.dropped_edge_strides_[0]} stride(s) at the start and "
                                   f"{a.dropped_edge_strides_[1]} at the end have missing samples; not analysed")
        out[name] = signal_summary(name, a, cfg, unit, kind, data)
        analyses[name] = (a, unit)
        rows += window_rows(name, a)
        emb_rows += embedding_rows(name, a)
        sec.checks += embedding_checks(name, a.delay_, a.dim_)
    sec.values["lyapunov"] = out
    sec.values["lyapunov_parameters"] = {
        "method": cfg.method, "strides": cfg.strides, "windows": cfg.windows, "follow": cfg.follow,
        "fit_short": list(cfg.fit_short), "fit_long": list(cfg.fit_long),
        "samples_per_stride": int(cfg.stride_samples or cfg.samples_per_stride), "side": side,
        "heel_strikes_from": origin, "normalisation": normalisation_text(cfg)}
    write_csv(outdir / "lyapunov_windows.csv", pd.DataFrame(rows))
    sec.tables.append({"file": "lyapunov_windows.csv", "caption": "λ_S and λ_L (⟨ln d⟩ per stride) per window"})
    write_csv(outdir / "divergence.csv", divergence_table(analyses))
    sec.tables.append({"file": "divergence.csv", "caption": "mean ± SD divergence curve ⟨ln d⟩ over windows"})
    if emb_rows:
        write_csv(outdir / "embedding.csv", pd.DataFrame(emb_rows))
        sec.tables.append({"file": "embedding.csv", "caption": "AMI (nats; bits for nonan) per lag and false "
                              "nearest neighbours (%) per dimension, first window"})
    if sens_rows:
        sec.values["sensitivity"] = sens_rows
        write_csv(outdir / "sensitivity.csv", pd.DataFrame(sens_rows))
        sec.tables.append({"file": "sensitivity.csv", "caption": "λ_S / λ_L (mean over windows) with one choice "
                              "changed at a time; change in % of the first row"})
    if figures:
        figs.divergence_figure(outdir, analyses, cfg)
        sec.figures.append({"file": "divergence.png", "caption": "Rosenstein divergence curves (mean ± SD over "
                               f"windows, method {cfg.method}) with the short ({cfg.fit_short[0]:g}–"
                               f"{cfg.fit_short[1]:g} strides) and long ({cfg.fit_long[0]:g}–{cfg.fit_long[1]:g} "
                               "strides) fit regions"})
        if emb_rows:
            figs.embedding_figure(outdir, analyses)
            sec.figures.append({"file": "embedding.png", "caption": "average mutual information per lag (delay = "
                                   "first minimum) and false nearest neighbours per dimension (first window)"})
        if sens_rows:
            figs.sensitivity_figure(outdir, sens_rows)
            sec.figures.append({"file": "sensitivity.png", "caption": "λ_S and λ_L per analysis choice (one "
                                   "change at a time from the first row)"})
    return sec


# ------------------------------------------------------------------------------------------ mos
def _mos(kind: str, data: Any, source: Path, outdir: Path, cfg: MoSConfig, events: Path | None,
         figures: bool) -> Section:
    """Margins of stability per step and side; the ``mos`` part of results.json."""
    sec = Section()
    if kind != "trial":
        raise InputError(source, "margins of stability need a marker recording (pelvis, heel, toe and 5th "
                         "metatarsal markers); got a table", field="input")
    trial = data
    com = com_from_pelvis(trial.markers, source)
    hs, origin, _ = heel_strikes(kind, trial, events, sec.warnings, cfg.events_from, source)
    sides = [cfg.side] if cfg.side else ["left", "right"]
    out, rows, per_side = {}, [], {}
    for side in sides:
        try:
            side_out = side_margins(trial.markers, com, trial.point_rate, hs[side], side, cfg.cutoff, cfg.filter_order)
        except InputError as exc:
            raise exc.with_path(source) from None
        sec.warnings += side_out.warnings
        if side_out.summary is None or side_out.check is None:  # side skipped (warned)
            continue
        out[side] = side_out.summary
        per_side[side] = side_out.steps
        rows += side_out.rows
        sec.checks.append(side_out.check)
    if not out:
        raise InputError(events or source, "no side has the pelvis, heel, toe and 5th-metatarsal markers and at "
                         "least 2 heel strikes (" + "; ".join(sec.warnings) + "); expected e.g. LASI/RASI/LPSI/"
                         "RPSI, LHEE, LTOE, LMT5 and heel-strike events (or --events FILE.csv)", field="markers")
    sec.values["mos"] = out
    sec.values["mos_parameters"] = {"cutoff_hz": cfg.cutoff, "filter_order": cfg.filter_order, "g": GRAVITY,
                                    "step": "heel strike to next heel strike of the same foot",
                                    "heel_strikes_from": origin}
    write_csv(outdir / "mos_steps.csv", pd.DataFrame(rows))
    sec.tables.append({"file": "mos_steps.csv", "caption": "margins of stability per step (m)"})
    if figures:
        figs.mos_figure(outdir, per_side)
        sec.figures.append({"file": "mos_steps.png", "caption": "MoS_ML (minimum per step, XcoM to 5th "
                            "metatarsal) and MoS_AP (maximum per step, XcoM to toe), per step and side"})
    return sec


# ------------------------------------------------------------------------------------------ run
_LYAP_FIELDS = {f.name for f in fields(LyapunovConfig)}
_MOS_FIELDS = {f.name for f in fields(MoSConfig)}


def configs(analysis: str = "lyapunov", **options: Any) -> tuple[LyapunovConfig, MoSConfig]:
    """Settings objects from keyword options (the fields of :class:`LyapunovConfig` and :class:`MoSConfig`;
    ``side`` and ``events_from`` go to both)."""
    unknown = sorted(set(options) - _LYAP_FIELDS - _MOS_FIELDS)
    if unknown:
        raise InputError(None, f"unknown option(s) {unknown}; expected {sorted(_LYAP_FIELDS | _MOS_FIELDS)}",
                         field=unknown[0])
    lyap = LyapunovConfig(**{k: v for k, v in options.items() if k in _LYAP_FIELDS})
    mos = MoSConfig(**{k: v for k, v in options.items() if k in _MOS_FIELDS})
    return lyap, mos


def run(input: Path, outdir: Path, *, analysis: str = "lyapunov", lyapunov: LyapunovConfig | None = None,
        mos: MoSConfig | None = None, events: Path | None = None, figures: bool = True, **options: Any) -> dict:
    """Lyapunov exponents and / or margins of stability of one recording.

    Parameters
    ----------
    input
        Recording, trial directory, or table (``time`` column + signal columns; a bare column
        of numbers needs ``stride_samples``).
    outdir
        Output directory (created).
    analysis
        ``"lyapunov"``, ``"mos"`` or ``"both"``.
    lyapunov, mos
        Settings (:class:`~gaitlab.stability.config.LyapunovConfig`, :class:`~gaitlab.stability.config.MoSConfig`);
        default: built from ``options``.
    events
        CSV ``time, side, label`` with heel strikes (used by ``events_from`` ``auto`` / ``file``).
    figures
        Write the PNG figures.
    options
        Fields of the settings objects (e.g. ``method="bruijn"``, ``strides=30``, ``side="left"``,
        ``cutoff=6.0``) when the objects are not given.

    Returns
    -------
    The results dict written to ``outdir/results.json`` (:class:`StabilityResult`, schema-checked);
    ``parameters`` holds the settings objects.
    """
    source = Path(input)
    if analysis not in ("lyapunov", "mos", "both"):
        raise InputError(None, f"analysis {analysis!r}; expected lyapunov, mos or both", field="analysis")
    lyap_o, mos_o = configs(analysis, **options)
    lyap = lyapunov or lyap_o
    mcfg = mos or mos_o
    events = None if events is None else Path(events)
    if events is not None and not events.is_file():
        raise InputError(events, "no such events file; expected a CSV with time, side, label")
    kind, data = load_input(source)
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    sections = []
    if analysis in ("lyapunov", "both"):
        sections.append(_lyapunov(kind, data, source, outdir, lyap, events, figures))
    if analysis in ("mos", "both"):
        sections.append(_mos(kind, data, source, outdir, mcfg, events, figures))
    parameters: dict[str, Any] = {"events": None if events is None else str(events), "figures": bool(figures)}
    if analysis in ("lyapunov", "both"):
        parameters["lyapunov"] = lyap.to_json()
    if analysis in ("mos", "both"):
        parameters["mos"] = mcfg.to_json()
    result = StabilityResult.from_sections(sections, input=str(source), analysis=analysis, parameters=parameters)
    return result.write_dict(outdir / "results.json")


# ------------------------------------------------------------------------------------------ compare
def compare(a: Path, b: Path, outdir: Path, *, alpha: float | None = None) -> dict:
    """Wilcoxon rank-sum between two conditions from two ``stability`` output directories.

    Samples are the per-window exponents (``lyapunov_windows.csv``: λ_S and λ_L per signal) and
    the per-step margins (``mos_steps.csv``: MoS_ML and MoS_AP per side) — as the paper compares
    controllers over 25 windows and 175 steps.  Every measure present in both is tested.

    Returns
    -------
    dict with ``tests``: ``{"<signal or side>/<measure>": rank_sum(...)}`` plus ``checks``,
    ``warnings``, ``figures``, ``tables``; written to ``outdir/results.json`` and ``compare.csv``.
    """
    alpha = PAPER_ALPHA if alpha is None else float(alpha)

    sa, sb = read_condition(Path(a)), read_condition(Path(b))
    tests, rows, warnings = compare_conditions(sa, sb, alpha)
    res: dict[str, Any] = {"a": str(a), "b": str(b), "alpha": alpha, "tests": tests, "checks": [],
                           "warnings": warnings, "figures": [], "tables": []}
    if not rows:
        raise InputError(Path(b), "no measure in common with the first condition; expected outputs of the same "
                         "analysis", field="measures")
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    write_csv(outdir / "compare.csv", pd.DataFrame(rows))
    res["tables"].append({"file": "compare.csv", "caption": f"Wilcoxon rank-sum per measure (alpha {alpha:g}), "
                          "rank-biserial r > 0 when condition a is larger"})
    write_json(outdir / "results.json", res)
    return res
