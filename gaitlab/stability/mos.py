"""Margins of stability (Hof, Gazendam & Sinke 2005) as in the stability paper (seed 003) §II.E.2.

``XcoM = p + v / omega0`` with ``omega0 = sqrt(g / l)``; ``l`` is the mean Euclidean
distance between the heel marker and the CoM at heel strike.  Per step of one foot:

* ``MoS_ML`` = **minimum** mediolateral distance from the XcoM to the lateral border of
  the base of support (5th metatarsal head marker), positive when the XcoM is medial to it;
* ``MoS_AP`` = **maximum** anteroposterior distance from the XcoM to the anterior border
  (toe marker), positive when the XcoM is behind it.

Kinematics are low-pass filtered (Butterworth, 4th order, 5 Hz, zero lag) before the
velocity is taken.

Frames and units: gaitlab lab frame (X progression, Y left, Z up), m, m/s, s.  The walking
direction of each step is the sign of the mean CoM X velocity over the step, so walks in
-X (return legs) are handled: "anterior" is ``dir * X`` and "lateral" for the left foot is
``dir * Y`` (for the right foot ``-dir * Y``).

Differences to the paper
------------------------
* A "step" of a foot is the interval from its heel strike to its next heel strike (the
  paper analyses "175 steps" with heel strikes of the prosthetic foot only, which is this
  interval).
* "4th-order" is read as MATLAB's ``butter(4, fc)`` applied forward and backward
  (``filtfilt``), cutoff as designed (no double-pass correction).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitlab.errors import InputError
from gaitlab.gravity import GRAVITY
from gaitlab.signal import butter_lowpass, derivative
from gaitlab.stability.signals import FOOT_MARKERS, MT5_FALLBACK, TOE_FALLBACK, find_marker

#: Stability paper (seed 003) §II.E.2: mean heel–CoM distance at heel strike, m (l = 0.91 ± 0.01 m).
PAPER_L_M = 0.91
#: Plausible heel–CoM distance at heel strike, m: from a small child to a tall adult (the CoM
#: sits at ≈ 55 % of stature; statures 0.8-2.2 m).  Outside it the stage warns.
PLAUSIBLE_L_M = (0.3, 1.6)
#: gaitlab's tolerance (not published) for l against :data:`PAPER_L_M`, m: a different subject.
PENDULUM_CHECK_TOL_M = 0.15
#: Pendulum lengths a factor > 3 outside :data:`PLAUSIBLE_L_M`, m: the marker units are wrong
#: (mm read as m gives ~1000 m, m read as mm ~0.001 m); the stage refuses them.
UNIT_ERROR_L_M = (0.1, 5.0)
#: Same section: filter order and cutoff (Hz) of the kinematic low-pass.
PAPER_FILTER_ORDER = 4
PAPER_FILTER_CUTOFF_HZ = 5.0


def lowpass(x: np.ndarray, rate: float, cutoff: float = PAPER_FILTER_CUTOFF_HZ,
            order: int = PAPER_FILTER_ORDER) -> np.ndarray:
    """Zero-lag Butterworth as in the paper (``butter(order, cutoff)`` + filtfilt), axis 0; units kept."""
    return butter_lowpass(x, rate, cutoff, order=order, correct=False)


def pendulum_length(heel: np.ndarray, com: np.ndarray, hs_index: np.ndarray) -> float:
    """Mean heel–CoM Euclidean distance at the heel-strike frames, m.

    Parameters
    ----------
    heel, com
        (n, 3) positions, m, lab frame.
    hs_index
        Frame indices of the heel strikes.
    """
    d = np.linalg.norm(np.asarray(heel)[hs_index] - np.asarray(com)[hs_index], axis=1)
    d = d[np.isfinite(d)]
    if d.size == 0:
        raise InputError(None, "no heel strike with finite heel and CoM positions; cannot compute the "
                         "pendulum length l", field="heel_strikes")
    return float(np.mean(d))


def xcom(com: np.ndarray, com_vel: np.ndarray, length: float, g: float = GRAVITY) -> np.ndarray:
    """Extrapolated centre of mass ``p + v / sqrt(g / l)``.

    Parameters
    ----------
    com, com_vel
        (n, 3) CoM position (m) and velocity (m/s), lab frame.
    length
        Pendulum length ``l``, m (> 0).

    Returns
    -------
    (n, 3) XcoM, m, lab frame.
    """
    if not length > 0:
        raise InputError(None, f"pendulum length {length}; expected > 0 m", field="l")
    return np.asarray(com) + np.asarray(com_vel) / np.sqrt(g / length)


@dataclass
class StepMoS:
    """Per-step margins of one foot: frame ranges ``[start, stop)``, MoS in m, walking direction ±1."""

    start: np.ndarray
    stop: np.ndarray
    ml: np.ndarray
    ap: np.ndarray
    direction: np.ndarray
    heading_deg: np.ndarray | None = None


#: Mean horizontal CoM speed (m/s) below which a step has no heading (treadmill walking).
MIN_HEADING_SPEED = 0.3
#: Heading (deviation of the mean horizontal CoM velocity from the lab's ±X axis) above which the stage warns
#: that the lab-axis margins are not those of the walking direction (turning or diagonal walk).
MAX_HEADING_DEG = 15.0


def heading_deviation(com_vel: np.ndarray) -> float:
    """Angle (deg, 0..90) between the step's mean horizontal CoM velocity and the lab's ±X axis.

    Parameters
    ----------
    com_vel
        (k, 3) CoM velocity over the step, m/s, lab frame (NaN rows ignored).

    Returns
    -------
    The angle in degrees; NaN when the mean horizontal speed is below :data:`MIN_HEADING_SPEED` (e.g. on a
    treadmill).
    """
    v = np.nanmean(np.asarray(com_vel, dtype=float)[:, :2], axis=0)
    if not np.all(np.isfinite(v)) or np.hypot(*v) < MIN_HEADING_SPEED:
        return float("nan")
    return float(np.degrees(np.arctan2(abs(v[1]), abs(v[0]))))


def step_margins(xc: np.ndarray, com_vel: np.ndarray, mt5: np.ndarray, toe: np.ndarray, hs_index: np.ndarray,
                 side: str) -> StepMoS:
    """MoS_ML (minimum) and MoS_AP (maximum) per step of ``side``.

    Parameters
    ----------
    xc, com_vel
        (n, 3) XcoM (m) and CoM velocity (m/s), lab frame.
    mt5, toe
        (n, 3) 5th-metatarsal and toe marker of ``side``, m, lab frame.
    hs_index
        Sorted heel-strike frame indices of ``side``; step k is ``[hs[k], hs[k+1])``.
    side
        ``"left"`` or ``"right"``.

    Returns
    -------
    :class:`StepMoS`; steps with any missing sample are NaN.
    """
    if side not in ("left", "right"):
        raise InputError(None, f"side {side!r}; expected 'left' or 'right'", field="side")
    hs = np.asarray(hs_index, dtype=int)
    lat = 1.0 if side == "left" else -1.0
    starts, stops, ml, ap, dirs, heading = [], [], [], [], [], []
    for a, b in zip(hs[:-1], hs[1:], strict=True):
        if b - a < 2:
            continue
        vx = np.nanmean(com_vel[a:b, 0])
        direction = 1.0 if not np.isfinite(vx) or vx >= 0 else -1.0
        ml_t = lat * direction * (mt5[a:b, 1] - xc[a:b, 1])
        ap_t = direction * (toe[a:b, 0] - xc[a:b, 0])
        ok = np.all(np.isfinite(ml_t)) and np.all(np.isfinite(ap_t))
        starts.append(a)
        stops.append(b)
        ml.append(float(np.min(ml_t)) if ok else np.nan)
        ap.append(float(np.max(ap_t)) if ok else np.nan)
        dirs.append(direction)
        heading.append(heading_deviation(com_vel[a:b]))
    return StepMoS(np.array(starts, dtype=int), np.array(stops, dtype=int), np.array(ml), np.array(ap),
                   np.array(dirs), np.array(heading))


def margins_of_stability(com: np.ndarray, heel: np.ndarray, toe: np.ndarray, mt5: np.ndarray, rate: float,
                         hs_index: np.ndarray, side: str, cutoff: float = PAPER_FILTER_CUTOFF_HZ,
                         order: int = PAPER_FILTER_ORDER, length: float | None = None,
                         g: float = GRAVITY) -> tuple[StepMoS, float]:
    """Filter, compute the XcoM and the per-step margins of one foot.

    Parameters
    ----------
    com, heel, toe, mt5
        (n, 3) raw positions, m, lab frame (finite: fill gaps first).
    rate
        Sampling rate, Hz.
    hs_index
        Heel-strike frame indices of ``side`` (at least 2).
    length
        Pendulum length, m; default: mean heel–CoM distance at heel strike (filtered data).

    Returns
    -------
    steps, l
        Per-step margins (m) and the pendulum length used (m).
    """
    hs = np.unique(np.asarray(hs_index, dtype=int))
    n = np.asarray(com).shape[0]
    hs = hs[(hs >= 0) & (hs < n)]
    if hs.size < 2:
        raise InputError(None, f"{hs.size} heel strikes of the {side} foot inside the recording; MoS needs at "
                         "least 2 (one step)", field="heel_strikes")
    arrays = {"com": com, "heel": heel, "toe": toe, "mt5": mt5}
    filt = {}
    for name, a in arrays.items():
        a = np.asarray(a, dtype=float)
        if a.shape != (n, 3):
            raise InputError(None, f"{name} has shape {a.shape}; expected ({n}, 3)", field=name)
        if not np.all(np.isfinite(a)):
            raise InputError(None, f"{name} has {int((~np.isfinite(a)).any(axis=1).sum())} frames with missing "
                             "values; expected continuous markers (fill gaps first)", field=name)
        filt[name] = lowpass(a, rate, cutoff, order)
    vel = derivative(filt["com"], rate)
    l = pendulum_length(filt["heel"], filt["com"], hs) if length is None else float(length)
    xc = xcom(filt["com"], vel, l, g)
    return step_margins(xc, vel, filt["mt5"], filt["toe"], hs, side), l


def summarise(values: np.ndarray) -> dict:
    """``{"mean", "sd", "n"}`` over finite values (SD with ddof 1, None for a single value), m."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return {"mean": None, "sd": None, "n": 0}
    return {"mean": float(np.mean(v)), "sd": float(np.std(v, ddof=1)) if v.size > 1 else None, "n": int(v.size)}


@dataclass
class SideMargins:
    """The margins of one side (:func:`side_margins`).

    Attributes
    ----------
    summary
        The side's results.json entry (MoS_ML / MoS_AP mean, SD, n in m; ``l_m``; markers); None: side skipped.
    steps
        The per-step margins (m); None when skipped.
    rows
        The ``mos_steps.csv`` rows (times in s, margins in m).
    check
        The pendulum length next to the paper's; None when skipped.
    warnings
        What the side's analysis warned, in order.
    """

    summary: dict | None
    steps: StepMoS | None
    rows: list[dict]
    check: dict | None
    warnings: list[str]


def side_margins(markers: dict[str, np.ndarray], com: np.ndarray, rate: float, hs_times: np.ndarray, side: str,
                 cutoff: float, order: int) -> SideMargins:
    """Margins of stability of one side from a trial's markers ((n, 3) m, lab frame, at ``rate`` Hz), the CoM
    ((n, 3) m) and the side's heel-strike times (s): markers chosen with their fallbacks (each fallback
    warned), a side without the markers or with < 2 heel strikes skipped with a warning.

    Parameters
    ----------
    markers
        Marker name -> (n, 3) m, lab frame.
    com
        (n, 3) m, lab frame.
    rate
        Hz.
    hs_times
        Heel strikes of ``side``, s from the first sample.
    side
        ``left`` / ``right``.
    cutoff, order
        Low-pass cutoff (Hz) and order.

    Raises
    ------
    InputError
        A pendulum length no human has (marker units wrong), or what :func:`margins_of_stability` raises;
        the field names the side.
    """
    warnings: list[str] = []
    names = {role: find_marker(markers, FOOT_MARKERS[role][side]) for role in ("heel", "toe", "mt5")}
    if names["toe"] is None:
        names["toe"] = find_marker(markers, TOE_FALLBACK[side])
        if names["toe"] is not None:
            warnings.append(f"{side}: no toe marker; anterior BoS = {names['toe']}")
    if names["mt5"] is None:
        names["mt5"] = find_marker(markers, MT5_FALLBACK[side])
        if names["mt5"] is not None:
            warnings.append(f"{side}: no 5th-metatarsal marker; lateral BoS = {names['mt5']} (lateral "
                            "malleolus: MoS_ML to the ankle, smaller than to the 5th metatarsal head)")
    missing = [r for r, v in names.items() if v is None]
    if missing:
        warnings.append(f"{side}: no {', '.join(missing)} marker; side skipped")
        return SideMargins(None, None, [], None, warnings)
    idx = np.round(hs_times * rate).astype(int)
    if idx.size < 2:
        warnings.append(f"{side}: {idx.size} heel strikes; at least 2 needed, side skipped")
        return SideMargins(None, None, [], None, warnings)
    try:
        found = {r: v for r, v in names.items() if v is not None}  # every role, after the check above
        steps, length = margins_of_stability(com, markers[found["heel"]], markers[found["toe"]], markers[found["mt5"]],
                                             rate, idx, side, cutoff=cutoff, order=order)
    except InputError as exc:
        raise InputError(exc.path, exc.message, field=f"{side}.{exc.field}" if exc.field else side) from None
    if not UNIT_ERROR_L_M[0] <= length <= UNIT_ERROR_L_M[1]:  # no human: the marker units are wrong
        raise InputError(None, f"pendulum length l = {length:.4g} m; expected {PLAUSIBLE_L_M[0]:g}-"
                         f"{PLAUSIBLE_L_M[1]:g} m (markers in mm read as m, or m as mm?)", field=f"{side}.l")
    if not PLAUSIBLE_L_M[0] <= length <= PLAUSIBLE_L_M[1]:
        warnings.append(f"{side}: pendulum length l = {length:.3g} m outside the human range "
                        f"{PLAUSIBLE_L_M[0]:g}-{PLAUSIBLE_L_M[1]:g} m")
    if steps.heading_deg is not None and np.any(steps.heading_deg > MAX_HEADING_DEG):
        worst = float(np.nanmax(steps.heading_deg))
        warnings.append(f"{side}: the walking direction deviates up to {worst:.0f}° from the lab X axis "
                        f"(turning or diagonal walk, > {MAX_HEADING_DEG:g}°); MoS_ML / MoS_AP are measured "
                        "along the lab axes, not along the walking direction")
    ml_summary = summarise(steps.ml)
    summary = {"ml": ml_summary, "ap": summarise(steps.ap), "l_m": length, "markers": names}
    if ml_summary["n"] == 1:
        warnings.append(f"{side}: a single step: no step-to-step SD (null)")
    rows = [{"side": side, "step": k, "t_start_s": steps.start[k] / rate, "t_end_s": steps.stop[k] / rate,
             "mos_ml_m": steps.ml[k], "mos_ap_m": steps.ap[k], "direction": int(steps.direction[k])}
            for k in range(steps.ml.size)]
    check = {"name": f"{side} pendulum length l", "measured": length, "published": PAPER_L_M, "unit": "m",
             "tolerance": PENDULUM_CHECK_TOL_M, "pass": bool(abs(length - PAPER_L_M) <= PENDULUM_CHECK_TOL_M),
             "source": "stability paper (seed 003) §II.E.2 (l = 0.91 ± 0.01 m; different subject)"}
    return SideMargins(summary, steps, rows, check, warnings)
