"""AVSPA: asymmetric variable-stiffness powered ankle (Sun, He, Vujaklija; seed 000).

Leaf-spring stiffness law (eq. 3), binary switching of the working spring by the sign of the
deflection, continuous stiffness adjustment by the roller position (self-locking lead screw),
torque T = K(θ_eq − θ) (eq. 4), identification of the unpublished geometry from the measured
ranges (§IV.A), and a time-stepped simulation of the passive / semi-active / active modes over
a gait cycle (§III.C.2, Fig. 11–12) with the measured actuator limits (§IV.B–C).

Conventions
-----------
Inside gaitlab the ankle angle φ is dorsiflexion + (rad) and the torque T is the internal
ankle moment, plantarflexion + (N·m). The paper's angle θ is plantarflexion + (θ increases
in CP, decreases in CD), so θ = −φ and eq. 4 reads T = K·(φ − φ_eq): a dorsiflexing deflection
d = φ − φ_eq > 0 loads the stiffer CD-side spring (I = 0.188 mm⁴, the paper's positive
deformations 0.01…11.17°), a plantarflexing one the softer CP-side spring (I = 0.094 mm⁴,
deformations −29.74…−0.02°).

Geometry
--------
Eq. 3, K = 3nEI(x + a)²/x³, is the cantilever law δ = PL³/3EI (eq. 2) seen from the joint:
the roller sits at radius x + a from the rotation centre O (a = distance O → clamped end A of
the leaf, x = AH = free length between clamp and roller), a joint rotation φ moves the contact
by (x + a)φ and the load P = T/(x + a). So x is the *effective length*, not the roller travel
r ∈ [0, 35] mm of §III.C.1.1: x = r + x₀ with an unpublished offset x₀ > 0 (the stiffness is
finite at r = 0 and maximal there, Fig. 8). a and x₀ are identified by :func:`identify_geometry`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.optimize import brentq, least_squares, minimize_scalar

from gaitlab.echo import stiffness_command
from gaitlab.errors import InputError

DEG = np.pi / 180.0

# ----------------------------------------------------------------------------- published constants
#: AVSPA §II.B: number of asymmetric leaf-spring pairs around the joint (n in eq. 3).
N_SPRING_PAIRS = 4
#: AVSPA §III.A: Young's modulus of the 55-Nitinol leaf springs, Pa.
E_NITINOL_PA = 50e9
#: AVSPA §III.A: area moment of inertia of the CP-side (softer) leaf, m⁴ (0.094 mm⁴).
I_CP_M4 = 0.094e-12
#: AVSPA §III.A: area moment of inertia of the CD-side (stiffer) leaf, m⁴ (0.188 mm⁴).
I_CD_M4 = 0.188e-12
#: AVSPA §III.C.1.1: roller travel, m (0 = maximum stiffness, 35 mm = minimum).
ROLLER_TRAVEL_M = 0.035
#: AVSPA §III.C.1.1: loading torque range of the stiffness measurement, ±N·m.
LOAD_RANGE_NM = 1.67
#: AVSPA §IV.A / Fig. 8b: measured stiffness range, CP side (lower spring), N·m/° (at 35 mm, 0 mm).
K_RANGE_CP_NM_DEG = (0.06, 87.04)
#: AVSPA §IV.A / Fig. 8b: measured stiffness range, CD side (higher spring), N·m/° (at 35 mm, 0 mm).
K_RANGE_CD_NM_DEG = (0.14, 169.03)
#: AVSPA §IV.A / Fig. 8a: measured angular deformation range, CP side, ° (at 35 mm, 0 mm).
DEFORM_RANGE_CP_DEG = (-29.74, -0.02)
#: AVSPA §IV.A / Fig. 8a: measured angular deformation range, CD side, ° (at 0 mm, 35 mm).
DEFORM_RANGE_CD_DEG = (0.01, 11.17)
#: AVSPA §IV.A: eq. 3 model minus measured stiffness at r = 0 mm, N·m/° (lower, higher spring).
MODEL_ERROR_AT_0_NM_DEG = (118.1, 241.1)
#: AVSPA §IV.A: the same errors as % of the measured values (lower, higher spring).
MODEL_ERROR_AT_0_PCT = (141.7, 148.9)
#: AVSPA §IV.A / Fig. 8b: stiffness RMSE of eq. 3 over 14–35 mm, % of measured (lower, higher spring).
STIFFNESS_RMSE_14_35_PCT = (7.7, 8.4)
#: AVSPA §IV.C / Fig. 10: time for full roller travel 0 → 35 mm (softening), s, all loads.
SOFTEN_FULL_TRAVEL_S = 0.8
#: AVSPA §IV.C / Fig. 10: time for full travel 35 → 0 mm (stiffening) at loads 1 / 1.67 / 2 N·m, s.
STIFFEN_FULL_TRAVEL_S = {1.0: 0.9, 1.67: 1.0, 2.0: 1.3}
#: AVSPA §IV.C: the largest load at which the actuators were characterised, N·m (gait torque scale).
MAX_CHARACTERISED_LOAD_NM = max(STIFFEN_FULL_TRAVEL_S)
#: AVSPA §IV.B: maximum reliable principal-motor speed (sinusoid period ≥ 3 s over ±90°), rad/s.
PRINCIPAL_MAX_SPEED_RAD_S = 120.0 * DEG
#: AVSPA §IV.B / §V: roller range used in stance (CP, CD), m.
STANCE_ROLLER_RANGE_M = (0.014, 0.035)
#: AVSPA §IV.B: roller kept within 14 mm in swing (position control with low tracking error), m.
SWING_ROLLER_M = 0.014
#: AVSPA §IV.E: stance stiffness-tracking RMSE, N·m/rad (HMI demonstration).
STANCE_STIFFNESS_RMSE_NM_RAD = 0.75
#: AVSPA §IV.E: the same RMSE as % of the desired stiffness.
STANCE_STIFFNESS_RMSE_PCT = 6.9
#: AVSPA §IV.E: delay from the swing stiffening command (after TO) to the stiffness peak, s.
SWING_STIFFENING_DELAY_S = 0.21
#: AVSPA §IV.E: peak stiffness reached in swing, N·m/rad.
SWING_PEAK_STIFFNESS_NM_RAD = 22.87
#: AVSPA §IV.E: RMSE between the performed equilibrium angle and the command θ_est, deg.
EQ_TRACKING_RMSE_DEG = 8.2
#: AVSPA §IV.E: the same RMSE as % of the commanded ankle-foot angle range.
EQ_TRACKING_RMSE_PCT = 25.0

MODES = ("passive", "semi-active", "active")
SIDES = {"cp": I_CP_M4, "cd": I_CD_M4}


def default_stiffness_map(angle: np.ndarray) -> tuple[float, float]:
    """Gain and offset mapping the angle range linearly onto the AVSPA CP-spring stiffness range.

    ``angle`` (n,) rad.  Range: :data:`K_RANGE_CP_NM_DEG` (AVSPA Fig. 8,
    N·m/°) converted to N·m/rad; most dorsiflexed -> stiffest.  Returns (gain N·m/rad per rad,
    offset N·m/rad).  A gaitlab choice — the paper only states that the relation is linear (the command law is
    :func:`gaitlab.echo.stiffness_command`).

    Parameters
    ----------
    angle
        The target angles (n,) the map spans, rad.
    """
    k_lo, k_hi = (np.degrees(1.0) * k for k in K_RANGE_CP_NM_DEG)  # N·m/deg -> N·m/rad
    a_lo, a_hi = float(np.min(angle)), float(np.max(angle))
    if a_hi - a_lo < 1e-9:
        return 0.0, float(k_lo)
    gain = (k_hi - k_lo) / (a_hi - a_lo)
    return float(gain), float(k_lo - gain * a_lo)


# ----------------------------------------------------------------------------- stiffness law

def leaf_stiffness(x: np.ndarray | float, a: float, inertia: float, n: int = N_SPRING_PAIRS,
                   e: float = E_NITINOL_PA) -> np.ndarray:
    """Eq. 3: joint stiffness K = 3nEI(x + a)²/x³, N·m/rad.

    Parameters
    ----------
    x : effective leaf length (clamp → roller), m, > 0.
    a : distance rotation centre → clamp, m.
    inertia : area moment of inertia of the working leaf, m⁴.
    n : number of leaf-spring pairs (:data:`N_SPRING_PAIRS`).
    e : Young's modulus of the leaves, Pa (:data:`E_NITINOL_PA`).
    """
    x = np.asarray(x, float)
    return 3.0 * n * e * inertia * (x + a) ** 2 / x**3


@dataclass(frozen=True)
class Geometry:
    """AVSPA geometry (eq. 3): the effective leaf length is x = r + offset for roller travel r.

    Attributes
    ----------
    a : distance rotation centre → clamp, m.
    offset : roller travel → effective-length offset, m.
    """

    a: float
    offset: float

    def stiffness(self, roller: np.ndarray | float, side: str) -> np.ndarray:
        """Stiffness of the ``side`` spring at roller travel ``roller``, N·m/rad.

        Parameters
        ----------
        roller : roller travel, m (scalar or array).
        side : ``"cp"`` or ``"cd"`` (the spring working in controlled plantarflexion / dorsiflexion).
        """
        return leaf_stiffness(np.asarray(roller, float) + self.offset, self.a, SIDES[side])

    def dstiffness(self, roller: np.ndarray | float, side: str) -> np.ndarray:
        """dK/dr, N·m/rad per m (negative: stiffness falls as the roller travels out).

        Parameters
        ----------
        roller : roller travel, m (scalar or array).
        side : ``"cp"`` or ``"cd"``.
        """
        x = np.asarray(roller, float) + self.offset
        c = 3.0 * N_SPRING_PAIRS * E_NITINOL_PA * SIDES[side]
        return -c * (x + self.a) * (x + 3.0 * self.a) / x**4

    def roller_for(self, k: float, side: str, lo: float = 0.0, hi: float = ROLLER_TRAVEL_M) -> float:
        """Inverse of eq. 3: roller travel (m) giving stiffness ``k`` (N·m/rad), bracketed in [lo, hi].

        Stiffness outside the bracket's range is clipped to the nearest end (the device saturates).

        Parameters
        ----------
        k : desired stiffness, N·m/rad (NaN gives ``lo``).
        side : ``"cp"`` or ``"cd"``.
        lo, hi : roller travel bracket, m.
        """
        k_hi, k_lo = float(self.stiffness(lo, side)), float(self.stiffness(hi, side))
        if not np.isfinite(k) or k >= k_hi:
            return lo
        if k <= k_lo:
            return hi
        return float(brentq(lambda r: float(self.stiffness(r, side)) - k, lo, hi, xtol=1e-9))


# ----------------------------------------------------------------------------- identification

@dataclass(frozen=True)
class Target:
    """One identification target.

    Attributes
    ----------
    name : label of the measured point.
    side : ``"cp"`` or ``"cd"``.
    roller : roller travel, m.
    k : measured stiffness, N·m/rad.
    """

    name: str
    side: str
    roller: float
    k: float


def measured_targets() -> list[Target]:
    """Targets from the measured ranges of §IV.A (stiffness and deformation under ±1.67 N·m).

    The range end with the highest stiffness (smallest deformation) is at r = 0, the softest at
    r = 35 mm (Fig. 8, §III.C.1.3). Deformations become stiffnesses K = 1.67 N·m / |Δθ|.
    """
    r0, r1 = 0.0, ROLLER_TRAVEL_M
    return [
        Target("K_cp(0 mm) 87.04 N·m/°", "cp", r0, K_RANGE_CP_NM_DEG[1] / DEG),
        Target("K_cp(35 mm) 0.06 N·m/°", "cp", r1, K_RANGE_CP_NM_DEG[0] / DEG),
        Target("K_cd(0 mm) 169.03 N·m/°", "cd", r0, K_RANGE_CD_NM_DEG[1] / DEG),
        Target("K_cd(35 mm) 0.14 N·m/°", "cd", r1, K_RANGE_CD_NM_DEG[0] / DEG),
        Target("1.67 N·m / 0.02° (cp, 0 mm)", "cp", r0, LOAD_RANGE_NM / abs(DEFORM_RANGE_CP_DEG[1] * DEG)),
        Target("1.67 N·m / 29.74° (cp, 35 mm)", "cp", r1, LOAD_RANGE_NM / abs(DEFORM_RANGE_CP_DEG[0] * DEG)),
        Target("1.67 N·m / 0.01° (cd, 0 mm)", "cd", r0, LOAD_RANGE_NM / (DEFORM_RANGE_CD_DEG[0] * DEG)),
        Target("1.67 N·m / 11.17° (cd, 35 mm)", "cd", r1, LOAD_RANGE_NM / (DEFORM_RANGE_CD_DEG[1] * DEG)),
    ]


def paper_model_targets() -> list[Target]:
    """Targets reproducing the paper's own eq. 3 curve rather than the measurements.

    At r = 0 the paper's model exceeds the measurement by 118.1 / 241.1 N·m/° = 141.7 / 148.9 %
    of the measured value (clearance at small deflections, §V), so the model value there is
    measured·(1 + error%) = 118.1/1.417 + 118.1 and 241.1/1.489 + 241.1 N·m/°; at 35 mm the
    model is within its 7.7 / 8.4 % RMSE of the measurements (same targets as the measured fit).
    """
    k_cp0 = (MODEL_ERROR_AT_0_NM_DEG[0] / (MODEL_ERROR_AT_0_PCT[0] / 100) + MODEL_ERROR_AT_0_NM_DEG[0]) / DEG
    k_cd0 = (MODEL_ERROR_AT_0_NM_DEG[1] / (MODEL_ERROR_AT_0_PCT[1] / 100) + MODEL_ERROR_AT_0_NM_DEG[1]) / DEG
    soft = [t for t in measured_targets() if t.roller > 0]
    return [Target("model K_cp(0 mm) (meas + 118.1 N·m/°)", "cp", 0.0, k_cp0),
            Target("model K_cd(0 mm) (meas + 241.1 N·m/°)", "cd", 0.0, k_cd0), *soft]


@dataclass
class Identification:
    """Result of :func:`identify_geometry`.

    Attributes
    ----------
    geometry : fitted ``a`` and ``offset`` (m).
    targets : the targets fitted.
    model : (n,) N·m/rad, eq. 3 at the targets.
    residual_pct : (n,) %, (model − target)/target.
    rmse_pct : RMS of ``residual_pct``.
    """

    geometry: Geometry
    targets: list[Target]
    model: np.ndarray
    residual_pct: np.ndarray
    rmse_pct: float

    def table(self) -> list[dict]:
        return [{"target": t.name, "side": t.side, "roller_m": t.roller, "target_Nm_rad": t.k,
                 "model_Nm_rad": float(m), "residual_pct": float(r)}
                for t, m, r in zip(self.targets, self.model, self.residual_pct, strict=True)]


def identify_geometry(targets: list[Target] | None = None) -> Identification:
    """Least-squares identification of (a, offset) from stiffness targets.

    Residuals are log(K_model/K_target): the targets span four orders of magnitude, so relative
    errors are fitted. Both sides share the geometry; they differ only by I (eq. 3).

    Parameters
    ----------
    targets : the stiffness targets; None: the measured ranges of §IV.A (:func:`measured_targets`).
    """
    targets = measured_targets() if targets is None else targets

    def res(p: np.ndarray) -> np.ndarray:
        g = Geometry(float(p[0]), float(p[1]))
        return np.array([np.log(float(g.stiffness(t.roller, t.side)) / t.k) for t in targets])

    sol = least_squares(res, x0=[0.02, 0.002], bounds=([1e-5, 1e-5], [0.5, 0.1]), x_scale=[0.01, 0.001],
                        xtol=1e-14, ftol=1e-14)
    g = Geometry(float(sol.x[0]), float(sol.x[1]))
    model = np.array([float(g.stiffness(t.roller, t.side)) for t in targets])
    resid = (model / np.array([t.k for t in targets]) - 1.0) * 100.0
    return Identification(g, targets, model, resid, float(np.sqrt(np.mean(resid**2))))


# ----------------------------------------------------------------------------- torque and actuators

def torque(angle: np.ndarray, angle_eq: np.ndarray, roller: np.ndarray, geometry: Geometry) -> np.ndarray:
    """Eq. 4 with binary switching: T = K_side(r)·(φ − φ_eq), N·m (plantarflexion +).

    The CD-side spring works for dorsiflexing deflections (φ > φ_eq), the CP-side spring otherwise.

    Parameters
    ----------
    angle, angle_eq : ankle and equilibrium angle, rad, dorsiflexion +.
    roller : roller travel, m.
    geometry : the AVSPA geometry.
    """
    d = np.asarray(angle, float) - np.asarray(angle_eq, float)
    k = np.where(d > 0, geometry.stiffness(roller, "cd"), geometry.stiffness(roller, "cp"))
    return k * d


def stiffening_time(load: float) -> float:
    """Full-travel stiffening time (s): linear between the measured points of §IV.C (0.9 / 1.0 / 1.3 s
    at 1 / 1.67 / 2 N·m), held constant outside them (no extrapolation).

    Parameters
    ----------
    load : torque on the joint, N·m (its magnitude is used).
    """
    loads = np.array(sorted(STIFFEN_FULL_TRAVEL_S))
    times = np.array([STIFFEN_FULL_TRAVEL_S[k] for k in loads])
    return float(np.interp(abs(load), loads, times))


def roller_step(r: float, r_cmd: float, load: float, dt: float) -> float:
    """Advance the roller (m) toward ``r_cmd`` for ``dt`` s at the measured lead-screw speeds.

    Softening (r increasing) at 35 mm / 0.8 s, stiffening at 35 mm / t(load); the screw is
    self-locking, so the roller holds position with the motor off.

    Parameters
    ----------
    r, r_cmd : roller travel now and commanded, m.
    load : torque on the joint, N·m (sets the stiffening speed, :func:`stiffening_time`).
    dt : time step, s.
    """
    if r_cmd > r:
        return min(r_cmd, r + ROLLER_TRAVEL_M / SOFTEN_FULL_TRAVEL_S * dt)
    return max(r_cmd, r - ROLLER_TRAVEL_M / stiffening_time(load) * dt)


def swing_roller_plan(r_to: float, r_hs: float, t_swing: float) -> tuple[float, float]:
    """Stiffest roller position reachable in swing and when to start softening again.

    From ``r_to`` (m) at toe off the roller stiffens (unloaded: the 1 N·m travel time, the
    lightest measured load) toward :data:`SWING_ROLLER_M`, then softens to ``r_hs`` by the next
    heel strike ``t_swing`` s later. Returns (peak position m, time after TO to start softening s).
    When the 14 mm setting is reached early, the roller holds it until the latest time that still
    lets it soften to ``r_hs`` by the heel strike.

    Parameters
    ----------
    r_to : roller travel at toe off, m.
    r_hs : roller travel wanted at the next heel strike, m.
    t_swing : swing duration, s.
    """
    v_st = ROLLER_TRAVEL_M / stiffening_time(0.0)
    v_so = ROLLER_TRAVEL_M / SOFTEN_FULL_TRAVEL_S
    r_pk = (r_to / v_st + r_hs / v_so - t_swing) / (1.0 / v_st + 1.0 / v_so)
    r_pk = float(np.clip(r_pk, SWING_ROLLER_M, max(r_to, r_hs)))
    t_reach = max(0.0, r_to - r_pk) / v_st
    t_turn = max(t_reach, t_swing - max(0.0, r_hs - r_pk) / v_so)
    return r_pk, t_turn


def rate_limit(x: np.ndarray, dt: float, vmax: float) -> np.ndarray:
    """``x`` followed with a maximum rate ``vmax``.

    Parameters
    ----------
    x : (n,) samples (any unit).
    dt : sample interval, s.
    vmax : maximum rate, units of x per s.
    """
    y = np.empty_like(x)
    y[0] = x[0]
    step = vmax * dt
    for i in range(1, x.size):
        y[i] = y[i - 1] + np.clip(x[i] - y[i - 1], -step, step)
    return y


# ----------------------------------------------------------------------------- gait simulation

#: Deflections smaller than this give no meaningful desired stiffness K = T/Δθ, rad.
MIN_DEFLECTION_RAD = 1.0 * DEG


@dataclass
class Simulation:
    """One AVSPA gait-cycle simulation (all arrays on ``time``).

    Attributes
    ----------
    mode : ``passive``, ``semi-active`` or ``active``.
    time : (n,) s from heel strike.
    angle, angle_eq : (n,) rad, ankle and equilibrium angle, dorsiflexion +.
    torque, torque_desired : (n,) N·m, device torque and scaled gait torque, plantarflexion +.
    stiffness, stiffness_desired, stiffness_command : (n,) N·m/rad, working-spring stiffness, the
        desired stiffness T/Δθ and the command (desired clipped to the 14–35 mm stance range); NaN
        where no desired stiffness exists.
    roller, roller_cmd : (n,) m, roller travel and its command.
    stance : (n,) bool, HS ≤ t < TO.
    events : dict of event times, s from HS.
    metrics : dict with stiffness_rmse_Nm_rad / _pct (vs the desired stiffness),
        stiffness_rmse_clipped_Nm_rad (vs the command), saturated_fraction, below_range_fraction,
        torque_rmse_Nm, swing_delay_s, motor_energy_J, motor_on_s, passive_roller_m.
    torque_scale : N·m on the device per N·m of gait moment (1 / body mass, or load_max / peak).
    """

    mode: str
    time: np.ndarray
    angle: np.ndarray
    angle_eq: np.ndarray
    torque: np.ndarray
    torque_desired: np.ndarray
    stiffness: np.ndarray
    stiffness_desired: np.ndarray
    roller: np.ndarray
    roller_cmd: np.ndarray
    stance: np.ndarray
    events: dict
    metrics: dict
    torque_scale: float
    stiffness_command: np.ndarray

    def frame(self):
        return pd.DataFrame({"time": self.time, "angle": self.angle, "angle_eq": self.angle_eq,
                             "torque": self.torque, "torque_desired": self.torque_desired,
                             "stiffness": self.stiffness, "stiffness_desired": self.stiffness_desired,
                             "stiffness_command": self.stiffness_command,
                             "roller": self.roller, "roller_cmd": self.roller_cmd,
                             "stance": self.stance.astype(int)})


def desired_stiffness(angle: np.ndarray, angle_eq: np.ndarray, torque_ref: np.ndarray,
                      stance: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Desired stiffness K = T/Δθ (eq. 1) where it is realisable, and the working side.

    Returns ``k`` (N·m/rad, NaN where |Δθ| < 1° or T and Δθ have opposite signs, or in swing)
    and ``side`` (+1 CD, −1 CP).

    Parameters
    ----------
    angle, angle_eq : (n,) rad, ankle and equilibrium angle, dorsiflexion +.
    torque_ref : (n,) N·m, the (scaled) gait torque, plantarflexion +.
    stance : (n,) bool, samples where a stiffness is wanted.
    """
    d = angle - angle_eq
    ok = stance & (np.abs(d) >= MIN_DEFLECTION_RAD) & (torque_ref * d > 0)
    k = np.full(d.shape, np.nan)
    k[ok] = torque_ref[ok] / d[ok]
    return k, np.where(d > 0, 1, -1)


def simulate(time: np.ndarray, angle: np.ndarray, moment: np.ndarray, events: dict, mode: str,
             geometry: Geometry, mass: float | None = None, load_max: float = LOAD_RANGE_NM,
             dt: float = 1e-3) -> Simulation:
    """Simulate the AVSPA over one gait cycle.

    Parameters
    ----------
    time : (n,) s, one cycle from heel strike to the next heel strike.
    angle : (n,) rad, reference ankle angle, dorsiflexion +.
    moment : (n,) N·m, reference internal ankle moment, plantarflexion +.
    events : times (s, same clock as ``time``) of "HS", "FF", "HO", "TO", "HS_next".
    mode : "passive", "semi-active" or "active".
    geometry : identified AVSPA geometry.
    mass : body mass, kg. The AVSPA is a bench prototype loaded with 1–2 N·m (§III.C.1.1:
        ±1.67 N·m; §IV.C: 1 / 1.67 / 2 N·m) while the ankle-foot angle is reproduced at full
        scale (§III.C.2.1). The paper does not state its torque scaling; its load range is the
        size of a body-mass-normalised ankle moment (peak ≈ 1.5–1.8 N·m/kg), so the gait torque is
        applied per kg (N·m/kg read as N·m on the prototype). Without a mass the stance peak is
        scaled to ``load_max``.
    load_max : N·m, stance peak of the scaled torque when ``mass`` is not given.
    dt : integration step, s.

    Notes
    -----
    Stance (HS ≤ t < TO): the angle is imposed by the ground (the bench's ground plate and
    principal motor reproduce the reference angle), the torque follows from eq. 4. Swing: the
    foot is unloaded, T = 0 and φ = φ_eq (quasi-static; the foot inertia of the prototype is not
    published, so the free vibration seen in passive mode is not modelled).

    * passive: φ_eq = φ(HS), roller fixed at the stance position minimising the stiffness RMSE.
    * semi-active: φ_eq = φ(HS); roller tracks x(K_des) in stance (K_des = T/Δθ clipped to the
      14–35 mm stance range), goes to 14 mm at TO and back to the heel-strike position in time
      for the next HS (the softening lead is planned from the known cycle).
    * active: semi-active roller plus the principal motor: φ_eq reset to φ at FF (end of CP),
      PP torque produced by φ_eq = φ − T_des/K, swing φ_eq follows the reference angle; φ_eq moves
      at most 120 °/s.
    """
    if mode not in MODES:
        raise InputError(None, f"mode '{mode}'; expected one of {', '.join(MODES)}", field="mode")
    for key in ("HS", "FF", "HO", "TO", "HS_next"):
        if key not in events:
            raise InputError(None, f"event {key} missing; expected HS, FF, HO, TO, HS_next", field="events")
    tt, phi_ref, t_ref, ev, scale = _reference_cycle(time, angle, moment, events, mass, load_max, dt)
    stance = tt < ev["TO"]
    cmd = _stance_commands(mode, geometry, tt, phi_ref, t_ref, stance, ev)
    phi, eq, trq, roller, energy, on_time = _run_cycle(mode, geometry, tt, phi_ref, t_ref, stance, ev, cmd, dt)
    k_dev, k_clip, metrics = _simulation_metrics(mode, geometry, tt, ev, stance, phi, eq, trq, t_ref, roller, cmd)
    metrics.update({"motor_energy_J": energy, "motor_on_s": on_time})
    metrics = {k: metrics[k] for k in _METRIC_ORDER}
    return Simulation(mode, tt, phi, eq, trq, t_ref, k_dev, cmd.k_cmd, roller, cmd.r_cmd, stance, ev, metrics, scale,
                      k_clip)


#: Keys of :attr:`Simulation.metrics`, in the order they are reported.
_METRIC_ORDER = ("stiffness_rmse_Nm_rad", "stiffness_rmse_pct", "torque_rmse_Nm", "stiffness_rmse_clipped_Nm_rad",
                 "saturated_fraction", "below_range_fraction", "desired_median_Nm_rad", "swing_delay_s",
                 "motor_energy_J", "motor_on_s", "passive_roller_m", "tracked_fraction",
                 "swing_peak_stiffness_Nm_rad", "peak_plantarflexion_deg")


def _reference_cycle(time: np.ndarray, angle: np.ndarray, moment: np.ndarray, events: dict, mass: float | None,
                     load_max: float, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict, float]:
    """The reference cycle on a ``dt`` grid from HS: (t s, angle rad, scaled torque N·m, events s, scale 1/kg)."""
    t0 = events["HS"]
    tt = np.arange(0.0, events["HS_next"] - t0 + 1e-12, dt)
    phi_ref = np.interp(tt + t0, time, angle)
    m_ref = np.interp(tt + t0, time, moment)
    ev = {k: v - t0 for k, v in events.items()}
    stance = tt < ev["TO"]
    peak = float(np.max(np.abs(m_ref[stance])))
    if peak <= 0:
        raise InputError(None, "ankle moment is zero throughout stance; expected a loaded stance", field="moment")
    scale = 1.0 / mass if mass is not None and np.isfinite(mass) and mass > 0 else load_max / peak
    return tt, phi_ref, m_ref * scale, ev, scale


@dataclass
class _Commands:
    """What the controller asks for over the cycle (before the roller dynamics)."""

    eq_cmd: np.ndarray  # (n,) rad, equilibrium-angle command
    side: np.ndarray  # (n,) spring side of the desired deflection (+1 CD, -1 CP)
    k_cmd: np.ndarray  # (n,) N·m/rad, desired stiffness T/dtheta (NaN where undefined)
    r_cmd: np.ndarray  # (n,) m, roller command (the swing part is re-planned at TO)
    r_pass: float  # m, passive mode's fixed roller position (NaN otherwise)
    r_hs: float  # m, roller position at heel strike (NaN in passive mode)


def _stance_commands(mode: str, geometry: Geometry, tt: np.ndarray, phi_ref: np.ndarray, t_ref: np.ndarray,
                     stance: np.ndarray, ev: dict) -> _Commands:
    """Equilibrium-angle and roller commands of ``mode`` (see :func:`simulate`'s Notes)."""
    n = tt.size
    phi_eq0 = float(phi_ref[0])
    eq_cmd = np.full(n, phi_eq0)
    k_des, side = desired_stiffness(phi_ref, eq_cmd, t_ref, stance)
    lo, hi = STANCE_ROLLER_RANGE_M
    valid = np.isfinite(k_des)
    if mode == "passive":
        def cost(r: float) -> float:
            k_dev = np.where(side > 0, geometry.stiffness(r, "cd"), geometry.stiffness(r, "cp"))
            return float(np.mean((k_dev[valid] - k_des[valid]) ** 2)) if valid.any() else 0.0

        r_pass = float(minimize_scalar(cost, bounds=(lo, hi), method="bounded",
                                       options={"xatol": 1e-7}).x)
        return _Commands(eq_cmd, side, k_des.copy(), np.full(n, r_pass), r_pass, float("nan"))
    # active: reset φ_eq at FF, then PP torque via φ_eq
    if mode == "active":
        eq_cmd = np.where(tt >= ev["FF"], np.interp(ev["FF"], tt, phi_ref), phi_eq0)
        k_des, side = desired_stiffness(phi_ref, eq_cmd, t_ref, stance & (tt < ev["HO"]))
        valid = np.isfinite(k_des)
    r_cmd = np.full(n, np.nan)
    for j in np.flatnonzero(valid):
        r_cmd[j] = geometry.roller_for(k_des[j], "cd" if side[j] > 0 else "cp", lo, hi)
    first = np.flatnonzero(valid)
    r_hs = r_cmd[first[0]] if first.size else hi
    # hold the last command through gaps in stance
    last = r_hs
    for i in range(n):
        if stance[i]:
            if np.isnan(r_cmd[i]):
                r_cmd[i] = last
            last = r_cmd[i]
    # swing: stiffen toward 14 mm, then soften in time for the next HS (planned on the known cycle
    # from the roller's actual position at TO, inside the time loop of _run_cycle)
    r_cmd[~stance] = r_hs
    return _Commands(eq_cmd, side, k_des.copy(), r_cmd, float("nan"), r_hs)


def _run_cycle(mode: str, geometry: Geometry, tt: np.ndarray, phi_ref: np.ndarray, t_ref: np.ndarray,
               stance: np.ndarray, ev: dict, cmd: _Commands, dt: float
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float, float]:
    """Integrate the roller and principal motor over the cycle.

    Returns (angle rad, equilibrium angle rad, torque N·m, roller m, motor energy J, motor on-time s);
    ``cmd.r_cmd``'s swing part is re-planned in place at toe-off.
    """
    n = tt.size
    r_cmd, eq_cmd, r_hs = cmd.r_cmd, cmd.eq_cmd, cmd.r_hs
    i_to = int(np.argmin(stance)) if not stance.all() else n
    roller = np.empty(n)
    roller[0] = r_cmd[0]
    trq = np.zeros(n)
    eq = eq_cmd.copy()
    if mode == "active":
        # PP: T_des = K (φ − φ_eq) with the current CD-side stiffness; swing: φ_eq tracks φ_ref
        pp = stance & (tt >= ev["HO"])
        eq_target = eq_cmd.copy()
        eq_target[~stance] = phi_ref[~stance]
        eq = np.empty(n)
        eq[0] = eq_target[0]
    phi = phi_ref.copy()
    step = PRINCIPAL_MAX_SPEED_RAD_S * dt
    energy = 0.0
    on_time = 0.0
    for i in range(n):
        if i == i_to and mode != "passive" and i:
            r_pk, t_turn = swing_roller_plan(roller[i - 1], r_hs, ev["HS_next"] - ev["TO"])
            sw = ~stance
            r_cmd[sw] = np.where(tt[sw] < ev["TO"] + t_turn, r_pk, r_hs)
        if i:
            load = abs(trq[i - 1])
            roller[i] = roller_step(roller[i - 1], r_cmd[i], load, dt)
        if mode == "active":
            if pp[i]:
                k_now = float(geometry.stiffness(roller[i], "cd"))
                target = phi_ref[i] - t_ref[i] / k_now
            else:
                target = eq_target[i]
            eq[i] = target if i == 0 else eq[i - 1] + np.clip(target - eq[i - 1], -step, step)
        if not stance[i]:
            phi[i] = eq[i]
        trq[i] = float(torque(phi[i], eq[i], roller[i], geometry)) if stance[i] else 0.0
        if i:
            dr = roller[i] - roller[i - 1]
            if dr != 0.0:
                on_time += dt
                d = phi[i] - eq[i]
                s = "cd" if d > 0 else "cp"
                # work delivered to the spring by the roller at fixed deflection: dU = ½ d² K'(r) dr
                dw = 0.5 * d * d * float(geometry.dstiffness(0.5 * (roller[i] + roller[i - 1]), s)) * dr
                energy += max(dw, 0.0)
    return phi, eq, trq, roller, energy, on_time


def _simulation_metrics(mode: str, geometry: Geometry, tt: np.ndarray, ev: dict, stance: np.ndarray,
                        phi: np.ndarray, eq: np.ndarray, trq: np.ndarray, t_ref: np.ndarray, roller: np.ndarray,
                        cmd: _Commands) -> tuple[np.ndarray, np.ndarray, dict[str, float]]:
    """(device stiffness N·m/rad, command clipped to the stance range N·m/rad, metrics without the motor's)."""
    lo, hi = STANCE_ROLLER_RANGE_M
    k_cmd, side = cmd.k_cmd, cmd.side
    d = phi - eq
    k_dev = np.where(d > 0, geometry.stiffness(roller, "cd"), geometry.stiffness(roller, "cp"))
    k_dev_side = np.where(side > 0, geometry.stiffness(roller, "cd"), geometry.stiffness(roller, "cp"))
    k_clip = k_cmd.copy()
    for j in np.flatnonzero(np.isfinite(k_cmd)):
        s = "cd" if side[j] > 0 else "cp"
        k_clip[j] = float(np.clip(k_cmd[j], geometry.stiffness(hi, s), geometry.stiffness(lo, s)))
    m = np.isfinite(k_clip)
    # RMSE against the desired stiffness itself (what the gait asks for) and against the command
    # clipped to the device's stance range (what the actuator can be asked to do); they differ by
    # the saturation, which is reported as the fraction of the defined samples outside the range.
    err = k_dev_side[m] - k_cmd[m]
    rmse = float(np.sqrt(np.mean(err**2))) if m.any() else float("nan")
    rmse_pct = float(rmse / np.mean(k_cmd[m]) * 100) if m.any() else float("nan")
    err_c = k_dev_side[m] - k_clip[m]
    rmse_clip = float(np.sqrt(np.mean(err_c**2))) if m.any() else float("nan")
    saturated = float(np.mean(np.abs(k_clip[m] - k_cmd[m]) > 1e-9 * np.abs(k_cmd[m]))) if m.any() else float("nan")
    below = float(np.mean(k_cmd[m] < k_clip[m])) if m.any() else float("nan")
    st = stance
    torque_rmse = float(np.sqrt(np.mean((trq[st] - t_ref[st]) ** 2)))
    # swing stiffening delay: TO -> stiffness within 1 % of its swing peak
    sw = ~stance & (tt < ev["HS_next"] - ev["HS"] - 1e-9)
    delay = float("nan")
    if mode != "passive" and sw.any():
        k_sw = geometry.stiffness(roller[sw], "cd")
        i_pk = int(np.argmax(k_sw))
        reach = np.flatnonzero(k_sw >= 0.99 * k_sw[i_pk])
        delay = float(tt[sw][reach[0]] - ev["TO"])
    metrics = {"stiffness_rmse_Nm_rad": rmse, "stiffness_rmse_pct": rmse_pct, "torque_rmse_Nm": torque_rmse,
               "stiffness_rmse_clipped_Nm_rad": rmse_clip, "saturated_fraction": saturated,
               "below_range_fraction": below,
               "desired_median_Nm_rad": float(np.median(k_cmd[m])) if m.any() else float("nan"),
               "swing_delay_s": delay,
               "passive_roller_m": cmd.r_pass, "tracked_fraction": float(m.sum() / max(1, st.sum())),
               "swing_peak_stiffness_Nm_rad": float(geometry.stiffness(roller[sw], "cd").max()) if sw.any()
               else float("nan"),
               "peak_plantarflexion_deg": float(-np.min(phi) / DEG)}
    return k_dev, k_clip, metrics


# ----------------------------------------------------------------------------- HMI (echo control) scenario

#: Working spring in the HMI demonstration: the foot hangs from the suspended prosthesis (§III.C.2.2),
#: so its weight deflects the joint into plantarflexion (φ < φ_eq) and loads the CP-side leaf.
HMI_SIDE = "cp"


def hmi_mean_desired_stiffness() -> float:
    """Mean desired stance stiffness of the HMI demonstration, N·m/rad.

    AVSPA §IV.E gives the stance tracking RMSE as 0.75 N·m/rad and as 6.9 % of the desired
    stiffness, so the desired stiffness averaged 0.75 / 0.069 = 10.87 N·m/rad.
    """
    return STANCE_STIFFNESS_RMSE_NM_RAD / (STANCE_STIFFNESS_RMSE_PCT / 100.0)


def hmi_stiffness_map(angle_stance: np.ndarray, geometry: Geometry, side: str = HMI_SIDE,
                      k_mean: float | None = None) -> dict:
    """Gain and offset of the echo-control stiffness command K = gain·θ + offset (AVSPA §III.C.2.2).

    The paper states only that the target stiffness is linear in the ankle-foot angle. gaitlab fixes
    the two unknowns from published quantities: the offset puts the mean command over the stance
    samples at :func:`hmi_mean_desired_stiffness` (10.87 N·m/rad, §IV.E), and the gain is the
    largest positive slope (stiffer in dorsiflexion, as the ankle's quasi-stiffness rises from CP to
    CD, §II.A) that keeps the command inside the stiffness range of the 14–35 mm stance roller range
    (§IV.B, §V) of the working spring over those samples.

    Parameters
    ----------
    angle_stance : (m,) rad, dorsiflexion +, ankle-foot angles of the stance samples the map is
        designed on (the training part of the recording).
    geometry : identified AVSPA geometry.
    side : working spring, "cp" or "cd".
    k_mean : mean command, N·m/rad (default: the published 10.87).

    Returns
    -------
    dict with gain (N·m/rad per rad), offset (N·m/rad), k_min, k_max (N·m/rad, the stance range)
    and k_mean.
    """
    a = np.asarray(angle_stance, float)
    if a.size < 2 or not np.all(np.isfinite(a)) or np.ptp(a) <= 0:
        raise InputError(None, f"{a.size} stance angles with range {np.ptp(a) if a.size else 0:.3g} rad; expected "
                         "finite, varying stance angles to design the stiffness command", field="angle")
    lo, hi = STANCE_ROLLER_RANGE_M
    k_min, k_max = float(geometry.stiffness(hi, side)), float(geometry.stiffness(lo, side))
    k_mean = hmi_mean_desired_stiffness() if k_mean is None else float(k_mean)
    if not k_min < k_mean < k_max:
        raise InputError(None, f"mean stiffness {k_mean:.3g} N·m/rad outside the {side} stance range "
                         f"{k_min:.3g}-{k_max:.3g} N·m/rad", field="k_mean")
    mean = float(a.mean())
    gain = min((k_mean - k_min) / (mean - a.min()), (k_max - k_mean) / (a.max() - mean))
    return {"gain": float(gain), "offset": float(k_mean - gain * mean), "k_min": k_min, "k_max": k_max,
            "k_mean": k_mean, "side": side}


@dataclass
class HmiSimulation:
    """The echo-controlled, suspended AVSPA (AVSPA §III.C.2.2 / §IV.E), all arrays on ``time``.

    Attributes
    ----------
    time : (n,) s, 1 kHz simulation clock (same clock as the input recording).
    input_angle : (n,) rad, intact-side (left) ankle-foot angle fed to the controller (held per sample).
    angle_est : (n,) rad, the controller's estimate of the prosthesis-side angle, dorsiflexion +.
    angle_eq : (n,) rad, performed equilibrium angle (principal motor, ≤ 120 °/s).
    stiffness_desired : (n,) N·m/rad, echo stiffness command in stance, NaN in swing.
    stiffness : (n,) N·m/rad, stiffness of the working spring at the roller position (eq. 3).
    roller, roller_cmd : (n,) m, roller travel and its command.
    stance : (n,) bool, prosthesis-side HS ≤ t < TO.
    strides : list of (HS, TO, next HS) times, s.
    per_stride : per stride swing duration, stiffening delay (s) and swing peak stiffness (N·m/rad).
    metrics : stiffness_rmse_Nm_rad, stiffness_rmse_pct, swing_delay_s (mean over strides),
        swing_peak_stiffness_Nm_rad, eq_rmse_deg, eq_rmse_pct, motor_on_s, saturated_fraction.
    side : the working spring, ``"cp"`` or ``"cd"``.
    """

    time: np.ndarray
    input_angle: np.ndarray
    angle_est: np.ndarray
    angle_eq: np.ndarray
    stiffness_desired: np.ndarray
    stiffness: np.ndarray
    roller: np.ndarray
    roller_cmd: np.ndarray
    stance: np.ndarray
    strides: list
    per_stride: list
    metrics: dict
    side: str

    def frame(self):
        return pd.DataFrame({"time": self.time, "input_angle": self.input_angle, "angle_est": self.angle_est,
                             "angle_eq": self.angle_eq, "stiffness_desired": self.stiffness_desired,
                             "stiffness": self.stiffness, "roller": self.roller, "roller_cmd": self.roller_cmd,
                             "stance": self.stance.astype(int)})


def _hmi_roller(tt: np.ndarray, idx: np.ndarray, k_cmd: np.ndarray, strides: list[tuple[float, float, float]],
                geometry: Geometry, side: str, dt: float) -> tuple[np.ndarray, np.ndarray, dict]:
    """Roller of the HMI scenario on ``tt`` (s): (position m, command m, swing plans by TO sample index).

    The stance command is x(K) per stream sample (``idx``: the stream sample held at each step), held;
    in swing the roller steps to the swing setting after TO and back in time for the next HS.
    """
    n = tt.size
    lo, hi = STANCE_ROLLER_RANGE_M
    # roller command per stream sample (held), then the swing plan
    samples, first = np.unique(idx, return_index=True)
    r_sample = np.array([geometry.roller_for(float(k_cmd[i]), side, lo, hi) for i in first])
    r_cmd = r_sample[np.searchsorted(samples, idx)]
    plans = {}
    for _hs, to, hs1 in strides:
        i_to = int(np.searchsorted(tt, to))
        i_h1 = min(int(np.searchsorted(tt, hs1)), n - 1)
        sw = (tt >= to) & (tt < hs1)
        r_cmd[sw] = r_cmd[i_h1]
        plans[i_to] = (to, hs1, sw, r_cmd[i_h1])
    roller = np.empty(n)
    roller[0] = r_cmd[0]
    for i in range(1, n):
        if i in plans:  # swing plan from the roller's actual position at TO
            to, hs1, sw, r_hs = plans[i]
            r_pk, t_turn = swing_roller_plan(roller[i - 1], r_hs, hs1 - to)
            r_cmd[sw] = np.where(tt[sw] < to + t_turn, r_pk, r_hs)
        roller[i] = roller_step(roller[i - 1], r_cmd[i], 0.0, dt)
    return roller, r_cmd, plans


def simulate_hmi(time: np.ndarray, input_angle: np.ndarray, controller, strides: list[tuple[float, float, float]],
                 geometry: Geometry, k_min: float, k_max: float, side: str = HMI_SIDE,
                 dt: float = 1e-3) -> HmiSimulation:
    """Echo control of the suspended AVSPA: stiffness tracking in stance, stiffening in swing.

    Parameters
    ----------
    time : (m,) s, uniform samples of the HMI stream (80 Hz in the paper).
    input_angle : (m,) rad, intact-side ankle-foot angle, dorsiflexion +.
    controller : a :class:`gaitlab.echo.EchoController` (trained estimator with ``gain`` and
        ``offset`` of the stiffness command); it is stepped once per input sample, causally.
    strides : (HS, TO, next HS) times of the prosthesis side, s, on the clock of ``time``; only
        strides whose HS comes after the controller's first full window are simulated.
    geometry : identified AVSPA geometry.
    k_min, k_max : N·m/rad, the command is clipped to this range (the stance roller range).
    side : working spring ("cp" when the foot hangs, see :data:`HMI_SIDE`).
    dt : simulation step, s (commands are held between stream samples).

    Notes
    -----
    Per stream sample: θ_est = controller.step(x); stance command K = gain·θ_est + offset
    (:func:`gaitlab.echo.stiffness_command`, clipped to [k_min, k_max]); roller command x(K) by the
    inverse of eq. 3. In swing the roller is commanded to the 14 mm swing setting (§IV.B) after TO,
    as a step, and back to the next stance command in time for the next HS (the swing duration is
    taken from the stride events, as the replayed bench data provide it; :func:`swing_roller_plan`).
    The roller moves at the measured lead-screw speeds for the lightest measured load (the foot is
    unloaded); the equilibrium angle follows θ_est at most at 120 °/s (§IV.B). The foot is suspended,
    so θ = θ_eq and no torque is produced (§III.C.2.2).

    Metrics follow §IV.E: stiffness RMSE between real and desired stiffness over stance (HS to TO),
    also as % of the mean desired stiffness; swing delay = time from TO (the stiffening command) to
    the swing stiffness peak, averaged over strides; equilibrium-angle RMSE vs θ_est, also as % of
    the commanded angle range.
    """
    time = np.asarray(time, float)
    x = np.asarray(input_angle, float)
    if time.shape != x.shape or time.size < 3 or not np.all(np.isfinite(x)):
        raise InputError(None, f"time {time.shape} and input angle {x.shape}; expected equal-length finite arrays",
                         field="input_angle")
    rate = 1.0 / float(np.median(np.diff(time)))
    est = np.empty(x.size)
    for i, xi in enumerate(x):
        est[i] = controller.step(float(xi))
    t_ready = time[min(controller.window - 1, time.size - 1)]
    strides = [s for s in strides if s[0] >= t_ready and s[2] <= time[-1] and s[0] < s[1] < s[2]]
    if not strides:
        raise InputError(None, "no complete prosthesis-side stride (HS, TO, next HS) after the estimator's first "
                         "window; expected a longer recording", field="events")
    tt = np.arange(strides[0][0], strides[-1][2] + 1e-12, dt)
    n = tt.size
    idx = np.clip(np.floor((tt - time[0]) * rate + 1e-9).astype(int), 0, x.size - 1)
    th_est = est[idx]
    k_cmd_all = np.asarray(stiffness_command(th_est, controller.gain, controller.offset, k_min, k_max), float)
    stance = np.zeros(n, bool)
    for hs, to, _ in strides:
        stance |= (tt >= hs) & (tt < to)
    per_stride = []
    roller, r_cmd, plans = _hmi_roller(tt, idx, k_cmd_all, strides, geometry, side, dt)
    k_dev = geometry.stiffness(roller, side)
    eq = rate_limit(th_est, dt, PRINCIPAL_MAX_SPEED_RAD_S)
    k_des = np.where(stance, k_cmd_all, np.nan)
    err = k_dev[stance] - k_des[stance]
    rmse = float(np.sqrt(np.mean(err**2)))
    for to, hs1, sw, _ in plans.values():
        k_sw = k_dev[sw]
        i_pk = int(np.argmax(k_sw))
        per_stride.append({"TO": float(to), "swing_s": float(hs1 - to), "delay_s": float(tt[sw][i_pk] - to),
                           "peak_Nm_rad": float(k_sw[i_pk]), "stiffness_at_TO_Nm_rad": float(k_sw[0])})
    unclipped = np.asarray(stiffness_command(th_est[stance], controller.gain, controller.offset), float)
    eq_rmse = float(np.sqrt(np.mean((eq - th_est) ** 2)))
    metrics = {"stiffness_rmse_Nm_rad": rmse, "stiffness_rmse_pct": float(rmse / np.mean(k_des[stance]) * 100),
               "desired_mean_Nm_rad": float(np.mean(k_des[stance])),
               "swing_delay_s": float(np.mean([p["delay_s"] for p in per_stride])),
               "swing_peak_stiffness_Nm_rad": float(np.mean([p["peak_Nm_rad"] for p in per_stride])),
               "eq_rmse_deg": float(np.degrees(eq_rmse)),
               "eq_rmse_pct": float(eq_rmse / np.ptp(th_est) * 100) if np.ptp(th_est) > 0 else float("nan"),
               "motor_on_s": float(np.count_nonzero(np.diff(roller)) * dt),
               "saturated_fraction": float(np.mean((unclipped < k_min) | (unclipped > k_max))),
               "n_strides": len(strides), "gain": float(controller.gain), "offset": float(controller.offset)}
    return HmiSimulation(tt, x[idx], th_est, eq, k_des, k_dev, roller, r_cmd, stance, strides, per_stride,
                         metrics, side)
