"""Stage ``stability``: Lyapunov exponents and margins of stability (stability paper, seed 003, §II.E).

``run(input, outdir, analysis="lyapunov" | "mos" | "both", ...)`` reads a recording (any
format :func:`gaitlab.io.read.read_trial` reads), a trial directory, or a table (CSV / text
with a ``time`` column, or a bare one-column series with ``stride_samples``), computes and
writes ``results.json``, CSV tables and PNG figures into ``outdir``.

Outputs (all written atomically):

* ``results.json`` — ``lyapunov``: per signal ``{"delay", "dim", "lambda_s", "lambda_s_sd",
  "lambda_l", "lambda_l_sd", "n_windows", "n_strides", ...}`` (λ in ⟨ln d⟩ per stride);
  ``mos``: per side ``{"ml": {"mean", "sd", "n"}, "ap": {...}, "l_m"}`` (m); plus
  ``checks``, ``warnings``, ``figures``, ``tables``, ``parameters``.
* ``lyapunov_windows.csv`` (per window exponents), ``divergence.csv`` (mean curves),
  ``mos_steps.csv`` (per step margins).
* ``divergence.png`` (curves with both fit regions), ``mos_steps.png`` (MoS per step).
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import numpy as np

from gaitlab.errors import InputError
from gaitlab.stability.lyapunov import (
    PAPER_FIT_LONG,
    PAPER_FIT_SHORT,
    PAPER_FOLLOW_STRIDES,
    PAPER_SAMPLES_PER_STRIDE,
    PAPER_STRIDES,
    PAPER_WINDOWS,
)
from gaitlab.stability.mos import PAPER_FILTER_CUTOFF_HZ, PAPER_FILTER_ORDER

log = logging.getLogger("gaitlab.stability")

COM_SIGNALS = ("com-ml", "com-ap", "com-vt")
TABLE_SUFFIXES = {".csv", ".tsv", ".txt", ".dat"}

#: Stability paper (seed 003) §II.E.1: published mean delay (samples) and embedding dimension per CoM velocity.
PAPER_DELAY = {"com-ml": 10.0, "com-ap": 6.47, "com-vt": 7.88}
PAPER_DIM = {"com-ml": 3.86, "com-ap": 4.0, "com-vt": 4.0}


# ------------------------------------------------------------------------------------------ input
def _read_table(path: Path) -> dict[str, np.ndarray]:
    """Columns of a numeric table: header row optional; one bare column becomes ``x``."""
    import pandas as pd

    sep = "\t" if path.suffix.lower() == ".tsv" else None
    try:
        first = path.read_text(encoding="utf-8", errors="strict").lstrip().splitlines()[:1]
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(path, f"cannot read as text ({exc})") from None
    if not first:
        raise InputError(path, "empty file; expected a numeric table")
    tokens = [t for t in first[0].replace(",", " ").replace(";", " ").split() if t]
    try:
        [float(t) for t in tokens]
        header = None
    except ValueError:
        header = 0
    try:
        df = pd.read_csv(path, sep=sep if sep else r"[,;\s]+", engine="python", header=header, comment="#")
    except (ValueError, pd.errors.ParserError) as exc:
        raise InputError(path, f"not a readable table ({exc})") from None
    if header is None:
        df.columns = ["x"] if df.shape[1] == 1 else [f"c{i}" for i in range(df.shape[1])]
    cols = {}
    for c in df.columns:
        v = pd.to_numeric(df[c], errors="coerce").to_numpy(dtype=float)
        if np.isnan(v).any():
            bad = int(np.nonzero(np.isnan(v))[0][0])
            raise InputError(path, f"non-numeric or missing value at data row {bad + 1}; expected numbers",
                             field=str(c))
        cols[str(c).strip()] = v
    if not cols or len(next(iter(cols.values()))) < 2:
        raise InputError(path, "fewer than 2 rows; expected a time series")
    if "time" in cols and np.any(np.diff(cols["time"]) <= 0):
        raise InputError(path, "time is not strictly increasing; expected increasing times in s", field="time")
    return cols


def _load(path: Path) -> tuple[str, Any]:
    """("trial", Trial) or ("table", columns)."""
    if not path.exists():
        raise InputError(path, "no such file or directory")
    if path.is_dir():
        from gaitlab.trial import Trial

        return "trial", Trial.load(path)
    if path.suffix.lower() in TABLE_SUFFIXES:
        # recognised recording formats (Xsens, gaitmap mocap, ...) go to the reader first
        try:
            from gaitlab.io.read import sniff_format

            fmt = sniff_format(path)
        except (ImportError, InputError):
            fmt = None
        if fmt in (None, "table", "csv", "unknown"):
            return "table", _read_table(path)
    from gaitlab.io.read import read_trial

    return "trial", read_trial(path)


def read_events_csv(path: Path) -> list[tuple[float, str, str]]:
    """``time, side, label`` rows of an events CSV (time in s)."""
    import pandas as pd

    try:
        df = pd.read_csv(path)
    except (OSError, ValueError, pd.errors.ParserError) as exc:
        raise InputError(path, f"not a readable CSV ({exc}); expected columns time, side, label") from None
    cols = {c.strip().lower(): c for c in df.columns}
    missing = [c for c in ("time", "side", "label") if c not in cols]
    if missing:
        raise InputError(path, f"missing column(s) {missing}; expected time, side, label", field="columns")
    t = pd.to_numeric(df[cols["time"]], errors="coerce").to_numpy(dtype=float)
    if np.isnan(t).any():
        raise InputError(path, "non-numeric time; expected seconds", field="time")
    return [(float(a), str(b).strip().lower(), str(c)) for a, b, c in
            zip(t, df[cols["side"]], df[cols["label"]], strict=True)]


class _Ev:
    def __init__(self, time: float, side: str, label: str):
        self.time, self.side, self.label = time, side, label


def _heel_strikes(kind: str, data: Any, events_file: Path | None, warnings: list[str] | None = None
                  ) -> dict[str, np.ndarray]:
    """Heel-strike times per side: the events file, else the trial's events, else Zeni et al. 2008 from markers."""
    from gaitlab.stability.signals import FOOT_MARKERS, com_from_pelvis, find_marker, heel_strikes_from_events

    if events_file is not None:
        evs = [_Ev(*row) for row in read_events_csv(Path(events_file))]
    elif kind == "trial":
        evs = data.events
    else:
        evs = []
    out = {s: heel_strikes_from_events(evs, s) for s in ("left", "right")}
    if evs and warnings is not None:  # heel strikes at the wrong instants give wrong margins: say so
        from gaitlab.events import from_file_events, sequence_problems

        try:
            warnings += sequence_problems(from_file_events(evs, events_file))
        except InputError as exc:
            warnings.append(f"events: {exc.message}")
    if events_file is None and kind == "trial" and not any(v.size for v in out.values()):
        try:
            from gaitlab.events import zeni_events

            pelvis = com_from_pelvis(data.markers)
        except (ImportError, InputError):
            return out
        for side in ("left", "right"):
            heel = find_marker(data.markers, FOOT_MARKERS["heel"][side])
            toe = find_marker(data.markers, FOOT_MARKERS["toe"][side] + FOOT_MARKERS["mt5"][side])
            if heel is None or toe is None:
                continue
            ev = zeni_events(data.markers[heel], data.markers[toe], pelvis, data.point_rate, side)
            out[side] = np.sort(ev.loc[ev["label"] == "HS", "time"].to_numpy(dtype=float))
        if warnings is not None and any(v.size for v in out.values()):
            warnings.append("no heel-strike events in the recording: detected from heel / toe / pelvis markers "
                            "(Zeni et al. 2008, gaitlab.events.zeni_events)")
    return out


def _pick_side(hs: dict[str, np.ndarray], side: str | None, source: Path) -> str:
    if side is not None:
        if side not in hs:
            raise InputError(source, f"side {side!r}; expected left or right", field="side")
        return side
    return "left" if hs["left"].size >= hs["right"].size else "right"


def _series(kind: str, data: Any, name: str, source: Path) -> tuple[np.ndarray, np.ndarray, str]:
    """(t in s, series, unit) for a signal name."""
    from gaitlab.stability.signals import COMPONENT_AXIS, com_from_pelvis, com_velocity

    if kind == "table":
        if name not in data:
            raise InputError(source, f"no column {name!r}; available: {sorted(data)}", field="signal")
        x = data[name]
        t = data["time"] if "time" in data else np.arange(x.shape[0], dtype=float)
        return t, x, "column unit"
    trial = data
    t = trial.time
    if name in COM_SIGNALS:
        com = com_from_pelvis(trial.markers, source)
        v = com_velocity(com, trial.point_rate)[:, COMPONENT_AXIS[name.split("-")[1]]]
        return t, v, "m/s"
    if "." in name:
        marker, axis = name.rsplit(".", 1)
        if axis in ("x", "y", "z") and trial.has_marker(marker):
            return t, trial.marker(marker)[:, "xyz".index(axis)], "m"
    if name in trial.analogs and trial.analog_rate:
        x = trial.analogs[name]
        return np.arange(x.shape[0]) / trial.analog_rate, x, trial.analog_units.get(name, "")
    raise InputError(source, f"unknown signal {name!r}; expected com-ml, com-ap, com-vt, MARKER.x|y|z or an "
                     "analog channel", field="signal")


def _trim_finite(t: np.ndarray, x: np.ndarray, source: Path, name: str) -> tuple[np.ndarray, np.ndarray]:
    ok = np.isfinite(x)
    if not ok.any():
        raise InputError(source, "no finite samples", field=name)
    a, b = np.nonzero(ok)[0][[0, -1]]
    t, x = t[a:b + 1], x[a:b + 1]
    if not np.all(np.isfinite(x)):
        raise InputError(source, f"{int((~np.isfinite(x)).sum())} missing samples inside the recording; expected a "
                         "continuous signal (fill gaps first)", field=name)
    return t, x


def _one_signal(kind: str, data: Any, source: Path, name: str, heel: np.ndarray | None, S: int, o: dict,
                res: dict) -> tuple[int, int, Any, list[int], str]:
    """Embedding and windowed exponents of one signal."""
    from gaitlab.stability.embedding import ami_delay, fnn_dimension
    from gaitlab.stability.lyapunov import lyapunov_windows
    from gaitlab.stability.signals import normalised_windows, stride_windows, window_offsets

    t, x, unit = _series(kind, data, name, source)
    t, x = _trim_finite(t, x, source, name)
    if heel is not None:
        wins = normalised_windows(t, x, heel, o["strides"], o["windows"], S)
        first = window_offsets(int(np.sum((heel >= t[0]) & (heel <= t[-1]))) - 1, o["strides"], o["windows"])
    else:
        wins = stride_windows(x, S, o["strides"], o["windows"])
        first = window_offsets(x.shape[0] // S, o["strides"], o["windows"])
    delay = o["delay"] if o["delay"] is not None else ami_delay(wins[0], bins=o["ami_bins"])
    if o["dim"] is not None:
        dim = int(o["dim"])
    else:
        dim, fr, reached = fnn_dimension(wins[0], delay, max_dim=o["max_dim"], threshold=o["fnn_threshold"])
        if not reached:
            res["warnings"].append(f"{name}: false nearest neighbours never fell below {o['fnn_threshold']:.0%} "
                                   f"up to dimension {o['max_dim']} (minimum {fr.min():.1%}); using dim {dim}")
    r = lyapunov_windows(wins, S, dim, delay, o["follow"], o["fit_short"], o["fit_long"], o["min_tsep"],
                         workers=o["workers"])
    return int(delay), int(dim), r, first, unit


# ------------------------------------------------------------------------------------------ lyapunov
def _lyapunov(kind: str, data: Any, source: Path, outdir: Path, o: dict, res: dict) -> None:
    import pandas as pd

    from gaitlab.io.atomic import write_csv
    from gaitlab.stability.lyapunov import fit_slope
    from gaitlab.stability.stats import MIN_STRIDES_VARIABILITY, stride_variability

    signals = list(o["signals"]) if o["signals"] else (list(COM_SIGNALS) if kind == "trial" else
                                                       [c for c in data if c != "time"][:1])
    stride_samples = o["stride_samples"]
    hs_side = None
    if stride_samples is None and kind == "table" and "time" not in data:
        raise InputError(source, "table has no 'time' column; heel-strike normalisation needs times in s "
                         "(or give --stride-samples N for an already normalised series)", field="time")
    if stride_samples is None:
        hs = _heel_strikes(kind, data, o["events"], res["warnings"])
        hs_side = _pick_side(hs, o["side"], source)
        heel = hs[hs_side]
        if heel.size < 2:
            raise InputError(o["events"] or source, f"{heel.size} heel strikes of the {hs_side} foot; the Lyapunov "
                             "analysis needs heel strikes (from the trial, --events FILE.csv) or --stride-samples N",
                             field="heel_strikes")
        S = int(o["samples_per_stride"])
        if heel.size >= 3:
            res["stride_variability"] = stride_variability(heel, MIN_STRIDES_VARIABILITY)
        if heel.size - 1 < MIN_STRIDES_VARIABILITY:
            res["warnings"].append(f"{heel.size - 1} strides (< {MIN_STRIDES_VARIABILITY}): no DFA / sample entropy "
                                   "of stride intervals")
    else:
        S = int(stride_samples)
        heel = None
    out, rows, curves = {}, [], {}
    for name in signals:
        try:
            delay, dim, r, first, unit = _one_signal(kind, data, source, name, heel, S, o, res)
        except InputError as exc:
            raise InputError(source, exc.message, field=f"{name}.{exc.field}" if exc.field else name) from None
        s = r.summary()
        entry = {"delay": int(delay), "dim": int(dim), "lambda_s": s["lambda_s"], "lambda_s_sd": s["lambda_s_sd"],
                 "lambda_l": s["lambda_l"], "lambda_l_sd": s["lambda_l_sd"], "n_windows": s["n_windows"],
                 "n_strides": int(o["strides"]), "min_tsep": s["min_tsep"], "samples_per_stride": S,
                 "unit": "<ln d> per stride", "signal_unit": unit}
        if stride_samples is not None and kind == "table" and "time" in data:
            dt = float(np.median(np.diff(data["time"])))
            entry["stride_time_s"] = S * dt
            entry["lambda_s_per_s"] = s["lambda_s"] / (S * dt)
            entry["lambda_l_per_s"] = s["lambda_l"] / (S * dt)
        out[name] = entry
        mean_curve = np.mean(r.curves, axis=0)
        curves[name] = (mean_curve, np.std(r.curves, axis=0), r, unit)
        for w in range(r.lambda_s.size):
            rows.append({"signal": name, "window": w, "first_stride": first[w], "lambda_s": r.lambda_s[w],
                         "lambda_l": r.lambda_l[w]})
        if name in PAPER_DELAY:
            res["checks"].append({"name": f"{name} delay (AMI)", "measured": float(delay),
                                  "published": PAPER_DELAY[name], "unit": "samples", "tolerance": 5.0,
                                  "pass": bool(abs(delay - PAPER_DELAY[name]) <= 5.0),
                                  "source": "stability paper (seed 003) §II.E.1; different subject and terrain"})
            res["checks"].append({"name": f"{name} embedding dimension (FNN)", "measured": float(dim),
                                  "published": PAPER_DIM[name], "unit": "", "tolerance": 1.0,
                                  "pass": bool(abs(dim - PAPER_DIM[name]) <= 1.0),
                                  "source": "stability paper (seed 003) §II.E.1; different subject and terrain"})
    res["lyapunov"] = out
    res["lyapunov_parameters"] = {"strides": o["strides"], "windows": o["windows"], "follow": o["follow"],
                                  "fit_short": list(o["fit_short"]), "fit_long": list(o["fit_long"]),
                                  "samples_per_stride": S, "side": hs_side,
                                  "normalisation": "given (stride_samples)" if stride_samples is not None else
                                  "first to last heel strike of each window resampled as a whole (cubic spline)"}
    write_csv(outdir / "lyapunov_windows.csv", pd.DataFrame(rows))
    res["tables"].append({"file": "lyapunov_windows.csv", "caption": "λ_S and λ_L (⟨ln d⟩ per stride) per window"})
    k = np.arange(next(iter(curves.values()))[0].shape[0]) / S
    div = {"k_strides": k}
    for name, (c, sd, _, _) in curves.items():
        div[f"{name}_mean"] = c
        div[f"{name}_sd"] = sd
    write_csv(outdir / "divergence.csv", pd.DataFrame(div))
    res["tables"].append({"file": "divergence.csv", "caption": "mean ± SD divergence curve ⟨ln d⟩ over windows"})
    if o["figures"]:
        _divergence_figure(outdir, curves, S, o, fit_slope)
        res["figures"].append({"file": "divergence.png", "caption": "Rosenstein divergence curves (mean ± SD over "
                               f"windows) with the short ({o['fit_short'][0]:g}–{o['fit_short'][1]:g} strides) and "
                               f"long ({o['fit_long'][0]:g}–{o['fit_long'][1]:g} strides) fit regions"})


def _divergence_figure(outdir: Path, curves: dict, S: int, o: dict, fit_slope: Any) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from gaitlab.io.atomic import save_figure

    n = len(curves)
    fig, axes = plt.subplots(1, n, figsize=(max(4.2 * n, 6.0), 4.0), squeeze=False)
    for ax, (name, (c, sd, r, unit)) in zip(axes[0], curves.items(), strict=True):
        k = np.arange(c.shape[0]) / S
        ax.plot(k, c, color="k", lw=1.2, label="mean ⟨ln d⟩")
        ax.fill_between(k, c - sd, c + sd, color="0.8", label="± SD over windows")
        for (a, b), col, lab, lam in ((o["fit_short"], "tab:red", "λ_S", r.lambda_s),
                                      (o["fit_long"], "tab:blue", "λ_L", r.lambda_l)):
            sel = (k >= a - 1e-9) & (k <= b + 1e-9)
            coef = np.polyfit(k[sel], c[sel], 1)
            ax.axvspan(a, b, color=col, alpha=0.08)
            ax.plot(k[sel], np.polyval(coef, k[sel]), color=col, lw=2,
                    label=f"{lab} = {np.mean(lam):.3f} ± {np.std(lam, ddof=1) if lam.size > 1 else 0:.3f}")
        ax.set_title(f"{name}: Rosenstein divergence ({r.lambda_s.size} windows)", fontsize=10)
        ax.set_xlabel("time after pairing (strides)")
        ax.set_ylabel(f"⟨ln d⟩  (d in {unit})")
        ax.legend(fontsize=8, loc="lower right")
        ax.grid(alpha=0.3)
    fig.tight_layout()
    save_figure(fig, outdir / "divergence.png")
    plt.close(fig)


# ------------------------------------------------------------------------------------------ mos
def _mos(kind: str, data: Any, source: Path, outdir: Path, o: dict, res: dict) -> None:
    import pandas as pd

    from gaitlab.io.atomic import write_csv
    from gaitlab.stability.mos import (
        PAPER_L_M,
        PLAUSIBLE_L_M,
        UNIT_ERROR_L_M,
        G,
        margins_of_stability,
        summarise,
    )
    from gaitlab.stability.signals import FOOT_MARKERS, TOE_FALLBACK, com_from_pelvis, find_marker

    if kind != "trial":
        raise InputError(source, "margins of stability need a marker recording (pelvis, heel, toe and 5th "
                         "metatarsal markers); got a table", field="input")
    trial = data
    com = com_from_pelvis(trial.markers, source)
    hs = _heel_strikes(kind, trial, o["events"], res["warnings"])
    sides = [o["side"]] if o["side"] else ["left", "right"]
    out, rows, per_side = {}, [], {}
    for side in sides:
        names = {role: find_marker(trial.markers, FOOT_MARKERS[role][side]) for role in ("heel", "toe", "mt5")}
        if names["toe"] is None:
            names["toe"] = find_marker(trial.markers, TOE_FALLBACK[side])
            if names["toe"] is not None:
                res["warnings"].append(f"{side}: no toe marker; anterior BoS = {names['toe']}")
        missing = [r for r, v in names.items() if v is None]
        if missing:
            res["warnings"].append(f"{side}: no {', '.join(missing)} marker; side skipped")
            continue
        idx = np.round(hs[side] * trial.point_rate).astype(int)
        if idx.size < 2:
            res["warnings"].append(f"{side}: {idx.size} heel strikes; at least 2 needed, side skipped")
            continue
        try:
            steps, l = margins_of_stability(com, trial.markers[names["heel"]], trial.markers[names["toe"]],
                                            trial.markers[names["mt5"]], trial.point_rate, idx, side,
                                            cutoff=o["cutoff"], order=o["filter_order"])
        except InputError as exc:
            raise InputError(source, exc.message, field=f"{side}.{exc.field}" if exc.field else side) from None
        if not UNIT_ERROR_L_M[0] <= l <= UNIT_ERROR_L_M[1]:  # no human: the marker units are wrong
            raise InputError(source, f"pendulum length l = {l:.4g} m; expected {PLAUSIBLE_L_M[0]:g}-"
                             f"{PLAUSIBLE_L_M[1]:g} m (markers in mm read as m, or m as mm?)", field=f"{side}.l")
        if not PLAUSIBLE_L_M[0] <= l <= PLAUSIBLE_L_M[1]:
            res["warnings"].append(f"{side}: pendulum length l = {l:.3g} m outside the human range "
                                   f"{PLAUSIBLE_L_M[0]:g}-{PLAUSIBLE_L_M[1]:g} m")
        out[side] = {"ml": summarise(steps.ml), "ap": summarise(steps.ap), "l_m": l,
                     "markers": names}
        if out[side]["ml"]["n"] == 1:
            res["warnings"].append(f"{side}: a single step: no step-to-step SD (null)")
        per_side[side] = steps
        for k in range(steps.ml.size):
            rows.append({"side": side, "step": k, "t_start_s": steps.start[k] / trial.point_rate,
                         "t_end_s": steps.stop[k] / trial.point_rate, "mos_ml_m": steps.ml[k],
                         "mos_ap_m": steps.ap[k], "direction": int(steps.direction[k])})
        res["checks"].append({"name": f"{side} pendulum length l", "measured": l, "published": PAPER_L_M,
                              "unit": "m", "tolerance": 0.15, "pass": bool(abs(l - PAPER_L_M) <= 0.15),
                              "source": "stability paper (seed 003) §II.E.2 (l = 0.91 ± 0.01 m; different subject)"})
    if not out:
        raise InputError(o["events"] or source, "no side has the pelvis, heel, toe and 5th-metatarsal markers and at "
                         "least 2 heel strikes (" + "; ".join(res["warnings"]) + "); expected e.g. LASI/RASI/LPSI/"
                         "RPSI, LHEE, LTOE, LMT5 and heel-strike events (or --events FILE.csv)", field="markers")
    res["mos"] = out
    res["mos_parameters"] = {"cutoff_hz": o["cutoff"], "filter_order": o["filter_order"], "g": G,
                             "step": "heel strike to next heel strike of the same foot"}
    write_csv(outdir / "mos_steps.csv", pd.DataFrame(rows))
    res["tables"].append({"file": "mos_steps.csv", "caption": "margins of stability per step (m)"})
    if o["figures"]:
        _mos_figure(outdir, per_side)
        res["figures"].append({"file": "mos_steps.png", "caption": "MoS_ML (minimum per step, XcoM to 5th "
                               "metatarsal) and MoS_AP (maximum per step, XcoM to toe), per step and side"})


def _mos_figure(outdir: Path, per_side: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    from gaitlab.io.atomic import save_figure

    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6))
    colours = {"left": "tab:red", "right": "tab:blue"}
    for side, st in per_side.items():
        k = np.arange(st.ml.size) + 1
        for ax, v, lab in ((axes[0], st.ml, "MoS_ML"), (axes[1], st.ap, "MoS_AP")):
            ax.plot(k, v * 100, "o-", color=colours[side], ms=5 if k.size <= 30 else 2, lw=1 if k.size <= 30 else 0.6,
                    alpha=0.85, label=f"{side} (mean {np.nanmean(v) * 100:.1f} cm)")
            ax.set_ylabel(f"{lab} (cm)")
    n_steps = max((st.ml.size for st in per_side.values()), default=1)
    for ax, title in zip(axes, ("mediolateral: min per step", "anteroposterior: max per step"), strict=True):
        ax.set_xlabel("step number")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True, min_n_ticks=1))
        ax.set_xlim(0.5, n_steps + 0.5)  # integer ticks even for a single step
        ax.set_title(title)
        ax.axhline(0, color="0.5", lw=0.8)
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    fig.suptitle("Margin of stability per step (positive = extrapolated CoM inside the base of support)", fontsize=10)
    fig.tight_layout()
    save_figure(fig, outdir / "mos_steps.png")
    plt.close(fig)


# ------------------------------------------------------------------------------------------ run
def _range(v: Any, name: str) -> tuple[float, float]:
    if isinstance(v, str):
        parts = v.split(":")
        try:
            a, b = (float(p) for p in parts)
        except ValueError:
            raise InputError(None, f"{v!r}; expected START:END in strides, e.g. 0:1", field=name) from None
        return a, b
    a, b = v
    return float(a), float(b)


def run(input: Path, outdir: Path, *, analysis: str = "lyapunov", signals: list[str] | tuple[str, ...] | None = None,
        strides: int = PAPER_STRIDES, windows: int = PAPER_WINDOWS, follow: float = PAPER_FOLLOW_STRIDES,
        fit_short: Any = PAPER_FIT_SHORT, fit_long: Any = PAPER_FIT_LONG, delay: int | None = None,
        dim: int | None = None, stride_samples: int | None = None,
        samples_per_stride: int = PAPER_SAMPLES_PER_STRIDE, events: Path | None = None, side: str | None = None,
        min_tsep: int | None = None, max_dim: int = 10, fnn_threshold: float = 0.01, ami_bins: int | None = None,
        cutoff: float = PAPER_FILTER_CUTOFF_HZ, filter_order: int = PAPER_FILTER_ORDER, workers: int = 1,
        figures: bool = True) -> dict:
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
    signals
        Lyapunov signals: ``com-ml`` / ``com-ap`` / ``com-vt`` (CoM velocity, m/s, from the four
        pelvis markers), ``MARKER.x|y|z`` (m), analog channels, or table columns.  Default: the
        three CoM velocities (trial) or the first non-time column (table).
    strides, windows, follow
        Strides per window, number of overlapping windows, strides followed (paper: 150, 25, 10).
    fit_short, fit_long
        Fit regions in strides, ``(start, end)`` or ``"start:end"`` (paper: 0:1 and 4:10).
    delay, dim
        Embedding; default AMI first minimum / FNN on the first window.
    stride_samples
        The series is already normalised to this many samples per stride (no heel strikes needed).
    samples_per_stride
        Samples per stride of the time normalisation (paper: 100).
    events
        CSV ``time, side, label`` with heel strikes (overrides the trial's events).
    side
        Foot whose heel strikes define strides (default: the one with more) / the MoS side
        (default: both).
    cutoff, filter_order
        MoS low-pass (paper: 5 Hz, 4th order).

    Returns
    -------
    The results dict written to ``outdir/results.json``.
    """
    from gaitlab.io.atomic import write_json

    source = Path(input)
    if analysis not in ("lyapunov", "mos", "both"):
        raise InputError(None, f"analysis {analysis!r}; expected lyapunov, mos or both", field="analysis")
    if side is not None and side not in ("left", "right"):
        raise InputError(None, f"side {side!r}; expected left or right", field="side")
    if stride_samples is not None and int(stride_samples) < 2:
        raise InputError(None, f"stride_samples {stride_samples}; expected >= 2", field="stride_samples")
    for name, val in (("strides", strides), ("windows", windows), ("samples_per_stride", samples_per_stride)):
        if int(val) < 1:
            raise InputError(None, f"{name} {val}; expected >= 1", field=name)
    o = {"signals": signals, "strides": int(strides), "windows": int(windows), "follow": float(follow),
         "fit_short": _range(fit_short, "fit_short"), "fit_long": _range(fit_long, "fit_long"),
         "delay": None if delay is None else int(delay), "dim": dim, "stride_samples": stride_samples,
         "samples_per_stride": int(samples_per_stride), "events": None if events is None else Path(events),
         "side": side, "min_tsep": min_tsep, "max_dim": int(max_dim), "fnn_threshold": float(fnn_threshold),
         "ami_bins": ami_bins, "cutoff": float(cutoff), "filter_order": int(filter_order),
         "workers": int(workers), "figures": bool(figures)}
    if o["events"] is not None and not o["events"].is_file():
        raise InputError(o["events"], "no such events file; expected a CSV with time, side, label")
    kind, data = _load(source)
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    res: dict[str, Any] = {"input": str(source), "analysis": analysis, "checks": [], "warnings": [],
                           "figures": [], "tables": []}
    if analysis in ("lyapunov", "both"):
        _lyapunov(kind, data, source, outdir, o, res)
    if analysis in ("mos", "both"):
        _mos(kind, data, source, outdir, o, res)
    res["parameters"] = {k: (str(v) if isinstance(v, Path) else v) for k, v in o.items()}
    for w in res["warnings"]:
        log.warning("%s", w)
    write_json(outdir / "results.json", res)
    return res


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
    import pandas as pd

    from gaitlab.io.atomic import write_csv, write_json
    from gaitlab.stability.stats import PAPER_ALPHA, rank_sum

    alpha = PAPER_ALPHA if alpha is None else float(alpha)

    def samples(d: Path) -> dict[str, np.ndarray]:
        d = Path(d)
        if not d.is_dir():
            raise InputError(d, "not a directory; expected the output directory of 'gaitlab stability'")
        out: dict[str, np.ndarray] = {}
        for fname, key, measures in (("lyapunov_windows.csv", "signal", ("lambda_s", "lambda_l")),
                                     ("mos_steps.csv", "side", ("mos_ml_m", "mos_ap_m"))):
            p = d / fname
            if not p.is_file():
                continue
            try:
                df = pd.read_csv(p)
            except (OSError, ValueError, pd.errors.ParserError) as exc:
                raise InputError(p, f"not a readable CSV ({exc})") from None
            missing = [c for c in (key, *measures) if c not in df.columns]
            if missing:
                raise InputError(p, f"missing column(s) {missing}; expected a gaitlab stability table",
                                 field="columns")
            for group, sub in df.groupby(key):
                for m in measures:
                    v = pd.to_numeric(sub[m], errors="coerce").to_numpy(dtype=float)
                    out[f"{group}/{m}"] = v[np.isfinite(v)]
        if not out:
            raise InputError(d, "no lyapunov_windows.csv or mos_steps.csv; expected the output directory of "
                             "'gaitlab stability lyapunov|mos'")
        return out

    sa, sb = samples(Path(a)), samples(Path(b))
    res: dict[str, Any] = {"a": str(a), "b": str(b), "alpha": alpha, "tests": {}, "checks": [], "warnings": [],
                           "figures": [], "tables": []}
    rows = []
    for name in sorted(set(sa) & set(sb)):
        if sa[name].size == 0 or sb[name].size == 0:
            res["warnings"].append(f"{name}: no finite values in one condition; not tested")
            continue
        r = rank_sum(sa[name], sb[name], alpha)
        res["tests"][name] = r
        rows.append({"measure": name, **r})
    for name in sorted(set(sa) ^ set(sb)):
        res["warnings"].append(f"{name}: present in only one condition; not tested")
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
