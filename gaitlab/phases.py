"""Stance sub-phases CP / CD / PP and swing SW, per stride and side.

Definitions (Robotica 2023, Rostami Barooji et al., §2 and Fig. 1; AVSPA, Sun et al., §III.C.2.1,
Fig. 7 / 11 / 12):

* a stride runs from heel strike (HS) to the next HS of the same foot;
* FF, foot flat: the maximum plantarflexion (minimum ankle angle) between HS and MDF — the
  CP -> CD switch (AVSPA Fig. 7: "the nadir of the angle curve ... footflat (FF) event");
* MDF: the maximum dorsiflexion between HS and TO — the CD -> PP switch;
* TO: toe off, the one TO between HS and the next HS;
* CP = HS -> FF, CD = FF -> MDF, PP = MDF -> TO, SW = TO -> next HS.

FF and MDF are taken at the sample of the extremum (resolution one sample).  A stride whose
events are missing, repeated or out of order (``HS < FF < MDF < TO < next HS`` violated), longer
than ``max_stride``, with a stance outside :data:`gaitlab.events.WALKING_STANCE_PCT` of the stride
(HS / TO labels swapped) or not covered by the angle record is **kept in the table with
``status = "dropped"`` and the reason**, never silently removed.

Arrays: ``time`` (n,) s; ``angle`` (n,) rad, ankle dorsiflexion positive (gaitlab convention).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from gaitlab.events import WALKING_STANCE_PCT

PHASES = ("CP", "CD", "PP", "SW")
STRIDE_EVENTS = ("HS", "FF", "MDF", "TO")
#: phase -> (start event, end event) on the stride table
PHASE_BOUNDS = {"CP": ("HS", "FF"), "CD": ("FF", "MDF"), "PP": ("MDF", "TO"), "SW": ("TO", "HS_next"),
                "stance": ("HS", "TO")}
#: Tolerance when comparing event times with sample times, s (C3D event times are float32).
TIME_TOL = 1e-4
STRIDE_COLUMNS = (["side", "stride", "HS", "FF", "MDF", "TO", "HS_next", "cycle_s"]
                  + [f"{p}_s" for p in PHASES] + [f"{p}_pct" for p in PHASES] + ["stance_pct", "status", "reason"])


def strides(events: pd.DataFrame, time: np.ndarray, angle: np.ndarray, side: str,
            max_stride: float = 3.0) -> pd.DataFrame:
    """Segment one side into strides and find FF and MDF on the ankle angle.

    Parameters
    ----------
    events
        Event table (:mod:`gaitlab.events`): columns ``time`` (s), ``side``, ``label`` (HS / TO).
    time
        (n,) s, increasing, the time of each ankle angle sample.
    angle
        (n,) rad, ankle angle of ``side``, dorsiflexion positive.
    side
        ``"left"`` / ``"right"``.
    max_stride
        Longest plausible stride, s; longer ones mean a missed HS and are dropped.

    Returns
    -------
    pandas.DataFrame
        One row per HS of ``side`` (:data:`STRIDE_COLUMNS`): event times (s), durations (s) and
        % of the cycle of CP / CD / PP / SW, ``status`` (``"ok"`` / ``"dropped"``) and ``reason``.
    """
    t = np.asarray(time, dtype=float)
    a = np.asarray(angle, dtype=float)
    if t.ndim != 1 or t.shape != a.shape:
        raise ValueError(f"time {t.shape} and angle {a.shape} must be 1-D of equal length")
    ev = events[events["side"] == side]
    hs = np.sort(ev[ev["label"] == "HS"]["time"].to_numpy(dtype=float))
    to = np.sort(ev[ev["label"] == "TO"]["time"].to_numpy(dtype=float))
    hs, to = hs[np.isfinite(hs)], to[np.isfinite(to)]  # an event not observed (NaN) is no event
    rows = []
    for i, t0 in enumerate(hs):
        row: dict = {"side": side, "stride": i, "HS": t0}
        if i + 1 >= len(hs):
            rows.append(_dropped(row, "no next HS (end of the event record)"))
            continue
        t1 = hs[i + 1]
        row["HS_next"] = t1
        row["cycle_s"] = t1 - t0
        tos = to[(to > t0) & (to < t1)]
        if t1 - t0 > max_stride:
            rows.append(_dropped(row, f"stride of {t1 - t0:.3f} s longer than {max_stride} s (missed HS?)"))
            continue
        if tos.size == 0:
            rows.append(_dropped(row, "no TO between HS and the next HS"))
            continue
        if tos.size > 1:
            rows.append(_dropped(row, f"{tos.size} TO between HS and the next HS; expected one"))
            continue
        row["TO"] = t_to = float(tos[0])
        stance = 100.0 * (t_to - t0) / (t1 - t0)
        if not WALKING_STANCE_PCT[0] <= stance <= WALKING_STANCE_PCT[1]:
            rows.append(_dropped(row, f"stance {stance:.0f} % of the stride; expected {WALKING_STANCE_PCT[0]:g}-"
                                      f"{WALKING_STANCE_PCT[1]:g} % in walking (HS / TO labels swapped?)"))
            continue
        if t0 < t[0] - TIME_TOL or t_to > t[-1] + TIME_TOL:
            rows.append(_dropped(row, f"stance {t0:.3f}-{t_to:.3f} s outside the angle record "
                                      f"{t[0]:.3f}-{t[-1]:.3f} s"))
            continue
        idx = np.nonzero((t >= t0 - TIME_TOL) & (t <= t_to + TIME_TOL))[0]
        if idx.size < 3 or not np.all(np.isfinite(a[idx])):
            rows.append(_dropped(row, "ankle angle missing (NaN) or under 3 samples in stance"))
            continue
        i_mdf = idx[int(np.argmax(a[idx]))]
        sub = idx[idx <= i_mdf]
        i_ff = sub[int(np.argmin(a[sub]))]
        row["MDF"], row["FF"] = float(t[i_mdf]), float(t[i_ff])
        if i_ff == idx[0]:
            rows.append(_dropped(row, "FF at HS: no plantarflexion after heel strike (order HS < FF violated)"))
            continue
        if i_mdf == i_ff:
            rows.append(_dropped(row, "MDF at FF: no dorsiflexion in stance (order FF < MDF violated)"))
            continue
        if i_mdf == idx[-1]:
            rows.append(_dropped(row, "MDF at TO: no plantarflexion before toe off (order MDF < TO violated)"))
            continue
        cyc = t1 - t0
        bounds = [t0, row["FF"], row["MDF"], t_to, t1]
        for k, p in enumerate(PHASES):
            row[f"{p}_s"] = bounds[k + 1] - bounds[k]
            row[f"{p}_pct"] = 100.0 * row[f"{p}_s"] / cyc
        row["stance_pct"] = 100.0 * (t_to - t0) / cyc
        row["status"], row["reason"] = "ok", ""
        rows.append(row)
    df = pd.DataFrame(rows, columns=list(STRIDE_COLUMNS))
    return df


def _dropped(row: dict, reason: str) -> dict:
    row.update(status="dropped", reason=reason)
    return row


def all_strides(events: pd.DataFrame, time: np.ndarray, angles: dict[str, np.ndarray],
                max_stride: float = 3.0) -> pd.DataFrame:
    """:func:`strides` for every side in ``angles`` (side -> (n,) rad), concatenated."""
    parts = [strides(events, time, ang, side, max_stride) for side, ang in angles.items()]
    parts = [p for p in parts if len(p)]
    if not parts:
        return pd.DataFrame(columns=list(STRIDE_COLUMNS))
    return pd.concat(parts, ignore_index=True)


def stride_events(table: pd.DataFrame) -> pd.DataFrame:
    """Long table ``side, stride, event, time`` (event in HS FF MDF TO) of the ``ok`` strides."""
    ok = table[table["status"] == "ok"]
    rows = [{"side": r.side, "stride": int(r.stride), "event": e, "time": float(getattr(r, e))}
            for r in ok.itertuples() for e in STRIDE_EVENTS]
    return pd.DataFrame(rows, columns=["side", "stride", "event", "time"])


def phase_mask(time: np.ndarray, table: pd.DataFrame, phase: str, side: str | None = None) -> np.ndarray:
    """(n,) bool: samples of ``time`` (s) inside ``phase`` (CP CD PP SW stance; closed interval) of any ok stride."""
    t = np.asarray(time, dtype=float)
    start, end = PHASE_BOUNDS[phase]
    m = np.zeros(t.shape, dtype=bool)
    ok = table[table["status"] == "ok"]
    if side is not None:
        ok = ok[ok["side"] == side]
    for r in ok.itertuples():
        a, b = getattr(r, start), getattr(r, end)
        m |= (t >= a - TIME_TOL) & (t <= b + TIME_TOL)
    return m


def summary(table: pd.DataFrame) -> dict:
    """Per side: number of ok / dropped strides, mean ± SD of each phase (s and % cycle), drop reasons."""
    out: dict = {}
    for side, g in table.groupby("side", sort=True):
        ok = g[g["status"] == "ok"]
        d: dict = {"n_ok": int(len(ok)), "n_dropped": int((g["status"] == "dropped").sum()),
                   "dropped": [{"stride": int(r.stride), "reason": r.reason}
                               for r in g[g["status"] == "dropped"].itertuples()]}
        for col in ["cycle_s", "stance_pct"] + [f"{p}_s" for p in PHASES] + [f"{p}_pct" for p in PHASES]:
            v = ok[col].to_numpy(dtype=float)
            d[col] = {"mean": float(v.mean()) if v.size else None,
                      "sd": float(v.std(ddof=1)) if v.size > 1 else None}
        out[str(side)] = d
    return out
