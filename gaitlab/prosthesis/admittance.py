"""Admittance control of ankle quasi-stiffness (Karakasis, Salati, Artemiadis; seed 003, §II.C).

Control law (eq. 1–2): M = K_d(q_d − q_e)  ⇒  q_d = q_e + M/K_d, with M the measured ankle moment,
q_e the unloaded reference trajectory and K_d the desired stiffness. The prosthesis angle tracks
q_d at the paper's 100 Hz sensor rate (one-sample loop delay). Quasi-stiffness is measured at
mid-stance as in §III.A with :func:`gaitlab.stiffness.midstance_stiffness` (:func:`midstance_quasi_stiffness`
joins the cycles and builds the stride table it needs).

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
import pandas as pd

from gaitlab.errors import InputError
from gaitlab.gravity import GRAVITY as G
from gaitlab.stiffness import (
    MIDSTANCE_FRACTION_KARAKASIS,
    MIDSTANCE_TABLE_I_KARAKASIS,
    STANCE_FRACTION_KARAKASIS,
    midstance_stiffness,
)

DEG = np.pi / 180.0

#: Karakasis et al., §II.D: stiffness of the compliant treadmill surface, N/m (30 kN/m).
GROUND_STIFFNESS_N_M = 30e3
#: Karakasis et al., §III.A: prosthesis sensor rate, Hz.
SENSOR_RATE_HZ = 100.0
#: Stance and mid-stance fractions of the stability paper §III.A (constants live in gaitlab.stiffness).
STANCE_FRACTION = STANCE_FRACTION_KARAKASIS
MIDSTANCE_FRACTION = MIDSTANCE_FRACTION_KARAKASIS
#: Karakasis et al., Table I: desired stiffness of the admittance controller, N·m/deg.
KD_NM_DEG = (10.0, 15.0, 20.0)
#: Karakasis et al., Table I: measured mid-stance quasi-stiffness (mean, SD), N·m/deg, per K_d
#: (the published values themselves are gaitlab.stiffness.MIDSTANCE_TABLE_I_KARAKASIS).
QUASI_STIFFNESS_PUBLISHED = tuple(MIDSTANCE_TABLE_I_KARAKASIS[f"AC_Kd{k:g}"] for k in KD_NM_DEG)
#: Karakasis et al., Table I: tibia controller quasi-stiffness (mean, SD), N·m/deg.
TC_QUASI_STIFFNESS = MIDSTANCE_TABLE_I_KARAKASIS["TC"]


def cycle_table(n_samples: list[int], rate: float) -> tuple[np.ndarray, pd.DataFrame]:
    """Time base (s) of consecutive cycles of ``n_samples`` samples each at ``rate`` Hz, and their
    stride table (``side``, ``stride``, ``HS``, ``HS_next``) for :func:`gaitlab.stiffness.midstance_stiffness`.

    Cycle k occupies samples [Σ_{j<k} n_j, Σ_{j≤k} n_j); its HS is its first sample and HS_next the first
    sample of the next cycle (one sample period after its last one).
    """
    starts = np.concatenate([[0], np.cumsum(n_samples)]).astype(int)
    time = np.arange(starts[-1]) / rate
    table = pd.DataFrame({"side": "prosthesis", "stride": np.arange(len(n_samples)),
                          "HS": starts[:-1] / rate, "HS_next": starts[1:] / rate})
    return time, table


def midstance_quasi_stiffness(angles: list[np.ndarray], moments: list[np.ndarray], rate: float) -> np.ndarray:
    """Mid-stance quasi-stiffness of consecutive cycles (each heel strike to the next), N·m/rad.

    The stability paper's method (§III.A) as implemented by :func:`gaitlab.stiffness.midstance_stiffness`:
    angle and moment low-passed (2nd-order 5 Hz Butterworth, zero lag) over the joined cycles, stance =
    first 65 % of each cycle, mid-stance = the instant at 60 % of stance, k = (dM/dt)/(dθ/dt) there.

    Parameters
    ----------
    angles : per cycle (n_k,) rad, dorsiflexion +; moments : per cycle (n_k,) N·m, plantarflexion +;
    rate : Hz.

    Raises
    ------
    InputError
        When a cycle is shorter than 20 samples or its tangent is undefined (angle stationary there).
    """
    sizes = [int(np.size(a)) for a in angles]
    if min(sizes) < 20:
        raise InputError(None, f"cycle of {min(sizes)} samples; expected at least 20", field="angle")
    time, table = cycle_table(sizes, rate)
    per, _ = midstance_stiffness(time, np.concatenate(angles), np.concatenate(moments), table)
    bad = per[per["status"] != "ok"]
    if len(bad) or len(per) != len(sizes):
        why = "; ".join(f"cycle {int(r.stride)}: {r.reason}" for r in bad.itertuples())
        raise InputError(None, f"mid-stance quasi-stiffness undefined ({why or 'cycle missing'})", field="angle")
    return per["k"].to_numpy(float)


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
    loop_gain: list[float]

    @property
    def stable(self) -> bool:
        """The sampled loop is stable in every cycle: ground rotational stiffness k_g·d² < K_d.

        With the one-sample delay the deviation from the reference obeys e[k] = −(k_g d²/K_d)·e[k−1].
        """
        return max(self.loop_gain) < 1.0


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
    k_refs = midstance_quasi_stiffness([c[0] for c in cycles], [c[1] for c in cycles], SENSOR_RATE_HZ)
    if np.any(k_refs <= 0):
        raise InputError(None, "reference moment does not rise with dorsiflexion at mid-stance; "
                         "expected a positive mid-stance quasi-stiffness", field="moment")
    ts, qs, qes, ms, gains = [], [], [], [], []
    t0 = 0.0
    for (q_ref, m_ref), k_ref in zip(cycles, k_refs, strict=True):
        n = q_ref.size
        q_e = q_ref - m_ref / k_ref
        i_ms = int(round(MIDSTANCE_FRACTION * STANCE_FRACTION * (n - 1)))
        d = abs(m_ref[i_ms]) / (mass * G)
        k_gr = k_ground * d * d
        gains.append(float(k_gr / kd))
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
    ks = midstance_quasi_stiffness(qs, ms, SENSOR_RATE_HZ).tolist()
    return AdmittanceRun(kd, np.concatenate(ts), np.concatenate(qs), np.concatenate(qes), np.concatenate(ms), ks,
                         gains)
