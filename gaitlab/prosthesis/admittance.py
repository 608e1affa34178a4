"""Admittance control of ankle quasi-stiffness (Karakasis, Salati, Artemiadis; seed 003, §II.C).

Control law (eq. 1–2): M = K_d(q_d − q_e)  ⇒  q_d = q_e + M/K_d, with M the measured ankle moment,
q_e the unloaded reference trajectory and K_d the desired stiffness. The prosthesis angle tracks
q_d at the paper's 100 Hz sensor rate (one-sample loop delay). Quasi-stiffness is measured at
mid-stance as in §III.A (:func:`midstance_quasi_stiffness`).

Angles rad (dorsiflexion +), moments N·m (internal, plantarflexion +), stiffness N·m/rad inside
and N·m/deg where named so.

Differences to the paper
------------------------
The ROA prosthesis, its tibia controller and its 377 kN/m spring lookup tables are not
published, so the simulated ankle is a generic admittance-controlled joint: q_e is the gait's own
unloaded trajectory q_ref − M_ref/K_ref, K_ref = the reference's mid-stance quasi-stiffness (the
role of the tibia controller's virtual unloaded reference: with K_d = K_ref the reference gait is
reproduced exactly), the
shank follows the reference kinematics, and the compliant 30 kN/m surface acts as a rotational
spring k_g·d² between foot and ground (d = COP lever arm at mid-stance, from the gait's moment
and body weight), so the moment reacts to deviations from the reference angle:
M = M_ref − k_g d² (q − q_ref).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitlab.errors import InputError

DEG = np.pi / 180.0
G = 9.81

#: Karakasis et al., §II.D: stiffness of the compliant treadmill surface, N/m (30 kN/m).
GROUND_STIFFNESS_N_M = 30e3
#: Karakasis et al., §III.A: prosthesis sensor rate, Hz.
SENSOR_RATE_HZ = 100.0
#: Karakasis et al., §III.A: stance = first 65 % of the gait cycle from heel strike.
STANCE_FRACTION = 0.65
#: Karakasis et al., §III.A: mid-stance = 60 % of stance.
MIDSTANCE_FRACTION = 0.60
#: Karakasis et al., §III.A: 2nd-order low-pass Butterworth, 5 Hz.
FILTER_ORDER, FILTER_CUTOFF_HZ = 2, 5.0
#: Karakasis et al., Table I: desired stiffness of the admittance controller, N·m/deg.
KD_NM_DEG = (10.0, 15.0, 20.0)
#: Karakasis et al., Table I: measured mid-stance quasi-stiffness (mean, SD), N·m/deg.
QUASI_STIFFNESS_PUBLISHED = ((10.1, 0.75), (15.3, 1.27), (21.4, 2.57))
#: Karakasis et al., Table I: tibia controller quasi-stiffness (mean, SD), N·m/deg.
TC_QUASI_STIFFNESS = (5.75, 0.12)
#: Half-width of the tangent fit around mid-stance, fraction of stance (gaitlab's choice).
TANGENT_HALF_WIDTH = 0.05


def midstance_quasi_stiffness(angle: np.ndarray, moment: np.ndarray, rate: float) -> float:
    """Mid-stance quasi-stiffness of one cycle (heel strike to heel strike), N·m/rad.

    Both signals are filtered (2nd-order 5 Hz Butterworth, zero lag); stance is the first 65 % of
    the cycle, mid-stance the instant at 60 % of stance; the slope is the least-squares tangent
    of the moment–angle curve over ±5 % of stance around it.

    Parameters
    ----------
    angle : (n,) rad, dorsiflexion +; moment : (n,) N·m, plantarflexion +; rate : Hz.

    Notes
    -----
    Local stand-in for ``gaitlab.stiffness`` (phases/stiffness issue) — to be consolidated there.
    """
    from gaitlab.signal import butter_lowpass

    n = angle.size
    if n < 20:
        raise InputError(None, f"cycle has {n} samples; expected at least 20", field="angle")
    a = butter_lowpass(np.asarray(angle, float), rate, FILTER_CUTOFF_HZ, FILTER_ORDER)
    m = butter_lowpass(np.asarray(moment, float), rate, FILTER_CUTOFF_HZ, FILTER_ORDER)
    stance_n = STANCE_FRACTION * (n - 1)
    c = MIDSTANCE_FRACTION * stance_n
    h = max(2.0, TANGENT_HALF_WIDTH * stance_n)
    idx = np.arange(int(np.floor(c - h)), int(np.ceil(c + h)) + 1)
    x = a[idx] - a[idx].mean()
    if np.ptp(x) <= 0:
        raise InputError(None, "angle is constant at mid-stance; quasi-stiffness undefined", field="angle")
    return float(np.sum(x * (m[idx] - m[idx].mean())) / np.sum(x * x))


@dataclass
class AdmittanceRun:
    """One admittance simulation: ``time`` (s), ``angle`` / ``angle_desired`` / ``angle_eq`` (rad),
    ``moment`` (N·m) per cycle sample; ``kd`` (N·m/rad) and the mid-stance quasi-stiffness per cycle."""

    kd: float
    time: np.ndarray
    angle: np.ndarray
    angle_eq: np.ndarray
    moment: np.ndarray
    quasi_stiffness: list[float]


def simulate(cycles: list[tuple[np.ndarray, np.ndarray]], kd: float, mass: float,
             k_ground: float = GROUND_STIFFNESS_N_M) -> AdmittanceRun:
    """Admittance-controlled ankle on compliant ground over several cycles.

    Parameters
    ----------
    cycles : per cycle (heel strike to heel strike) the reference angle (rad) and moment (N·m),
        sampled at :data:`SENSOR_RATE_HZ`.
    kd : desired stiffness, N·m/rad.
    mass : body mass, kg (COP lever arm d = M_ref(mid-stance)/(m g)).
    k_ground : surface stiffness, N/m.
    """
    if kd <= 0 or not np.isfinite(kd):
        raise InputError(None, f"K_d = {kd}; expected > 0 N·m/rad", field="kd")
    if not (mass > 0 and np.isfinite(mass)):
        raise InputError(None, f"body mass {mass}; expected > 0 kg", field="mass")
    ts, qs, qes, ms, ks = [], [], [], [], []
    t0 = 0.0
    for q_ref, m_ref in cycles:
        n = q_ref.size
        k_ref = midstance_quasi_stiffness(q_ref, m_ref, SENSOR_RATE_HZ)
        if k_ref <= 0:
            raise InputError(None, "reference moment does not rise with dorsiflexion at mid-stance; "
                             "expected a positive mid-stance quasi-stiffness", field="moment")
        q_e = q_ref - m_ref / k_ref
        i_ms = int(round(MIDSTANCE_FRACTION * STANCE_FRACTION * (n - 1)))
        d = abs(m_ref[i_ms]) / (mass * G)
        k_gr = k_ground * d * d
        q = np.empty(n)
        m = np.empty(n)
        q[0] = q_ref[0]
        m[0] = m_ref[0]
        for k in range(1, n):
            q[k] = q_e[k] + m[k - 1] / kd          # admittance law on the last measured moment
            m[k] = m_ref[k] - k_gr * (q[k] - q_ref[k])
        ts.append(t0 + np.arange(n) / SENSOR_RATE_HZ)
        t0 = ts[-1][-1] + 1 / SENSOR_RATE_HZ
        qs.append(q)
        qes.append(q_e)
        ms.append(m)
        ks.append(midstance_quasi_stiffness(q, m, SENSOR_RATE_HZ))
    return AdmittanceRun(kd, np.concatenate(ts), np.concatenate(qs), np.concatenate(qes), np.concatenate(ms), ks)
