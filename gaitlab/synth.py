"""Synthetic walking with exact ground truth for the sagittal model.

:func:`walk` builds a dynamically consistent walk of the 7-link model:

1. **Kinematics, feet on the floor** (:func:`cycle_design`, one symmetric cycle): hip and knee follow design
   splines (:data:`DESIGN_KEYPOINTS`, shaped after normative adult curves, :data:`WINTER_TARGET_SHAPES`); the
   stance foot rolls over its heel, lies flat, then rises about its toe, and the pelvis follows from the planted
   foot up the leg (no slip, sole on the floor); in double support the trailing knee and ankle keep its toe on
   its floor point (two-link inverse kinematics); the stride length closes the cycle.  Swing: design curves plus
   extra knee flexion for toe clearance.  Joint angles are then carried by 12-harmonic Fourier series in the
   gait phase, the pelvis height / horizontal oscillation by 4 harmonics (smoothed at heel strike, where the
   carrying leg changes); the left leg runs half a cycle later.
2. **Centre of pressure** — a small extra horizontal pelvis oscillation ξ (8 harmonics) steers the whole-body
   COP onto a heel -> toe path under the stance feet (:data:`COP_PATH`): ``ξ̈ = (c0 - d - δ) F_z / (M z_com)``
   exactly (a horizontal acceleration of the whole configuration shifts the COP by ``-z_com M ξ̈ / F_z``); the
   feet slide by ξ (a few mm), their height contact is kept.
3. **Variability** (``variability > 0``, seeded) — stride frequency, curve gains and offsets of every
   coordinate follow smooth random processes (cubic splines through one random knot per stride), so q, q̇, q̈
   stay exact and continuous.  ``sway`` adds a mediolateral pelvis / trunk sway to the markers.
4. **Ground reaction** — the whole-body dynamics (Pinocchio RNEA with no external load) give the wrench the
   ground must supply.  Single support: all of it on the stance foot, COP where the moment balance puts it
   (``x = -M_o / F_z``).  Double support: forces split by a raised-cosine weight ``w`` (trailing foot 1 -> 0);
   each foot's COP on its designed path, both shifted by the same residual so the force-weighted mean COP is
   the whole-body one (exact).
5. **Ground truth moments** — Pinocchio ``rnea`` per frame with the loads as ``fext``
   (:func:`gaitlab.dynamics.rnea_loop`), an independent route from the batched ID it checks.
6. **Markers** (leg2d/Winter-style names per side: ``{S}SHO {S}GTRO {S}LEK {S}LM {S}HEE {S}MT5
   {S}TOE``, pelvis ``LASI RASI LPSI RPSI``) in the lab (X progression, Y left, Z up, m), force
   plates (one per foot contact, or one per foot for long walks), events (Foot Strike / Foot Off
   per side).

The C3D goes through :func:`gaitlab.io.c3d.write_c3d`.  ``python -m gaitlab.synth --out data/demo``
regenerates the embedded demo trial.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy.interpolate import CubicSpline

from gaitlab.dynamics import FootLoad, IDResult, inverse_dynamics, rnea_loop
from gaitlab.errors import InputError
from gaitlab.model.anthropometry import WINTER_HEIGHT_FRACTIONS, segment_parameters
from gaitlab.model.sagittal import BodyParameters, SagittalModel, build_model, rotate
from gaitlab.trial import Event, ForcePlate, Subject, Trial

#: Target shapes of the sagittal joint angles, (% gait cycle from heel strike, degrees; hip flexion +, knee
#: flexion +, ankle dorsiflexion +): approximate normative adult values read off the curves of Winter (2009),
#: *Biomechanics and Motor Control of Human Movement*, 4th ed., Appendix A / Ch. 5 (natural cadence) — design
#: targets of this generator, not data.  :data:`DESIGN_KEYPOINTS` were tuned once so that the kinematics derived
#: from them (:func:`cycle_design`) follow these points (Nelder–Mead on the hip / knee keypoints, weights hip 0.5,
#: knee 0.5, ankle 2, pelvis speed fluctuation penalised; then the hip shifted +4° so that the mean COP falls on
#: :data:`COP_PATH` (δ ≈ 0) and the swing ankle set by hand for toe clearance; measured fit in tests/test_synth.py).
WINTER_TARGET_SHAPES: dict[str, list[tuple[float, float]]] = {
    "hip": [(0, 25), (10, 23), (30, 8), (50, -9), (60, -3), (75, 18), (87, 27)],
    "knee": [(0, 5), (15, 18), (40, 6), (60, 38), (73, 62), (88, 24)],
    "ankle": [(0, 0), (8, -5), (30, 5), (45, 10), (62, -18), (75, -8), (90, 0)],
}
#: Design keypoints (% cycle, degrees) of the periodic cubic splines that drive the walk: the hip curve as is; the
#: knee curve in single support and swing (the trailing leg's knee and ankle in double support come from keeping
#: its toe on the floor); the ankle curve in swing only (in stance the ankle follows from the foot rolling on the
#: floor; its stance keypoints only shape the spline).  Tuned values, see :data:`WINTER_TARGET_SHAPES`.
DESIGN_KEYPOINTS: dict[str, list[tuple[float, float]]] = {
    "hip": [(0, 28.55), (10, 25.16), (30, 2.3), (50, -10.85), (60, 1.25), (75, 20.39), (87, 34.73), (100, 28.55)],
    "knee": [(0, 2.76), (15, 14.42), (40, 0.13), (50, 15.68), (60, 50.15), (73, 35.83), (88, -0.07), (100, 2.76)],
    "ankle": [(0, 0.0), (8, -5.0), (30, 5.0), (45, 10.0), (62, -15.0), (72, 2.0), (85, 8.0), (100, 0.0)],
}
#: Foot roll-over in stance (fractions of the cycle): heel rocker from heel strike to foot flat at U_FOOT_FLAT,
#: foot flat, heel rising (rotation about the toe) from U_HEEL_OFF; fitted with the keypoints.
U_FOOT_FLAT, U_HEEL_OFF = 0.1214, 0.25
#: Least height of the swing foot's sole above the floor (away from toe off and heel strike), m.
SWING_CLEARANCE = 0.015
#: Trunk / pelvis pitch (forward lean +), rad: constant in the design (the variability modulates it).
PITCH_MEAN = 0.05
#: Harmonics of the Fourier series that carry the designed joint angles and pelvis motion (the designed curves
#: have kinks where the foot roll-over changes; 20 harmonics keep the stance sole within ~2 mm of the floor).
N_HARMONICS = 12
#: Harmonics of the pelvis height and horizontal oscillation: the designed pelvis path has a kink at each heel
#: strike (the leg carrying it changes); 8 harmonics keep its accelerations physiological (|z''| < 6 m/s²) at
#: the price of a few mm of sole-floor mismatch in stance (measured in tests/test_synth.py).
PELVIS_HARMONICS = 4
#: Designed centre-of-pressure path under each stance foot: (fraction of stance from heel strike to toe off,
#: fraction of the heel -> toe sole line): on the heel at contact, under the ankle (0.25) at about foot flat, on
#: the forefoot (0.79 = 0.14 m ahead of the ankle, the lever of a ~1.5 N·m/kg plantarflexor moment under ~1.1 body
#: weights) at the push-off peak, near the toe at toe off — the shape of a normal COP progression (design values).
COP_PATH = [(0.0, 0.0), (0.15, 0.25), (0.5, 0.5), (0.83, 0.7), (1.0, 0.85)]
#: Harmonics of the pelvis horizontal acceleration that steers the whole-body COP onto :data:`COP_PATH`.
PELVIS_X_HARMONICS = 8
#: Samples per cycle on which the design is computed.
DESIGN_SAMPLES = 1000
#: Gait timing as fractions of the right-leg cycle from right heel strike: toe off of each foot
#: (stance 60 %) and the double-support duration (10 %).
TOE_OFF, DOUBLE_SUPPORT = 0.60, 0.10
#: Foot sole geometry in the foot frame as fractions of foot length: heel, toe and 5th metatarsal x.
HEEL_X, TOE_X, MT5_X = -0.25, 0.75, 0.55
#: Point of the sole the foot rolls over from heel off to toe off (fraction of foot length from the ankle): the
#: toe tip — a rigid foot without toe joint rolling over its metatarsal heads would push its toe tip into the floor.
PIVOT_X = TOE_X
#: Lateral (Y) offsets of the hip, knee, ankle and foot markers of the left leg, m (right: negative).
LATERAL = 0.09
#: Most per-step plates :meth:`SynthWalk.to_trial` writes (42 plates x 6 channels <= 255 C3D analog channels).
MAX_STEP_PLATES = 40


# ============================================================================ curves
def fourier_fit(keypoints: list[tuple[float, float]], n_harmonics: int = N_HARMONICS) -> np.ndarray:
    """Coefficients ``[a0, a1, b1, a2, b2, ...]`` (rad) of a periodic curve through keypoints (%, deg)."""
    x = np.array([k[0] for k in keypoints]) / 100.0
    y = np.radians([k[1] for k in keypoints])
    if x[0] != 0 or x[-1] != 1 or abs(y[0] - y[-1]) > 1e-12:
        raise ValueError("keypoints must start at 0 % and end at 100 % with the same value")
    spline = CubicSpline(x, y, bc_type="periodic")
    u = np.arange(256) / 256
    c = np.fft.rfft(spline(u)) / 256
    coef = [c[0].real]
    for k in range(1, n_harmonics + 1):
        coef += [2 * c[k].real, -2 * c[k].imag]
    return np.array(coef)


def fourier_eval(coef: np.ndarray, phi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Value and first two derivatives with respect to the phase ``phi`` (rad) of a Fourier curve."""
    phi = np.asarray(phi, dtype=float)
    y = np.full_like(phi, coef[0])
    d1 = np.zeros_like(phi)
    d2 = np.zeros_like(phi)
    for k in range(1, (len(coef) - 1) // 2 + 1):
        a, b = coef[2 * k - 1], coef[2 * k]
        c, s = np.cos(k * phi), np.sin(k * phi)
        y += a * c + b * s
        d1 += k * (-a * s + b * c)
        d2 += -k * k * (a * c + b * s)
    return y, d1, d2


@dataclass
class Body:
    """Subject of the synthetic walk: mass kg, height m, and the derived model geometry."""

    mass: float = 70.0
    height: float = 1.75

    @property
    def foot_length(self) -> float:
        return WINTER_HEIGHT_FRACTIONS["foot_length"] * self.height

    @property
    def ankle_height(self) -> float:
        return WINTER_HEIGHT_FRACTIONS["ankle"] * self.height

    def parameters(self) -> BodyParameters:
        """Winter-table segment parameters; foot frame: origin at the ankle, X along the sole.

        The foot is defined by its markers as in leg2d (and as gaitlab's marker kinematics define it):
        length heel marker to MT5 marker, COM at their midpoint — so a trial read back from the
        markers gets the generating parameters.
        """
        f = WINTER_HEIGHT_FRACTIONS
        H = self.height
        p = self.foot_points()
        lengths = {"hat": (f["shoulder"] - f["hip"]) * H, "thigh": (f["hip"] - f["knee"]) * H,
                   "shank": (f["knee"] - f["ankle"]) * H, "foot": float(np.linalg.norm(p["MT5"] - p["HEE"]))}
        return segment_parameters(self.mass, lengths, foot_com=tuple(0.5 * (p["MT5"] + p["HEE"])))

    def foot_points(self) -> dict[str, np.ndarray]:
        """Foot-frame (x, z) m of the sole contact points and foot markers."""
        Lf, h = self.foot_length, self.ankle_height
        return {"heel_sole": np.array([HEEL_X * Lf, -h]), "toe_sole": np.array([TOE_X * Lf, -h]),
                "HEE": np.array([HEEL_X * Lf, -0.6 * h]), "MT5": np.array([MT5_X * Lf, -0.75 * h]),
                "TOE": np.array([TOE_X * Lf, -0.7 * h])}


@dataclass
class SynthWalk:
    """A synthetic walk and its ground truth.

    Attributes
    ----------
    time : (n,) s.
    model : the :class:`SagittalModel` (both legs) that generated it.
    q, qd, qdd : (n, 9) exact coordinates and derivatives (rad, m, per s, per s²).
    loads : ``{"left", "right"}`` -> :class:`FootLoad` (lab frame, N and N·m about the origin).
    truth : :class:`IDResult` of the per-frame Pinocchio route (the generating moments).
    markers : name -> (n, 3) m, lab frame.
    events : gait events.
    contacts : per foot, list of (t_strike, t_off) s.
    body : the subject.
    config : generator settings (JSON-serialisable).
    """

    time: np.ndarray
    model: SagittalModel
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    loads: dict[str, FootLoad]
    truth: IDResult
    markers: dict[str, np.ndarray]
    events: list[Event]
    contacts: dict[str, list[tuple[float, float]]]
    body: Body
    config: dict[str, Any] = field(default_factory=dict)

    def to_trial(self, plates: str = "auto") -> Trial:
        """The walk as a gaitlab :class:`Trial` (markers, force plates at the point rate, events).

        ``plates="per_step"``: one 0.5 × 0.2 m plate per foot contact, centred under the foot at
        mid-stance (a walkway); ``"per_foot"``: one plate per foot spanning the walk (like a split-belt
        treadmill, for long walks); ``"auto"``: per step up to :data:`MAX_STEP_PLATES` contacts (a C3D
        holds at most 255 analog channels, 6 per plate), else per foot.
        """
        if plates == "auto":
            plates = "per_step" if sum(map(len, self.contacts.values())) <= MAX_STEP_PLATES else "per_foot"
        rate = float(self.config["rate"])
        n = self.time.size
        fps: list[ForcePlate] = []
        for side in ("left", "right"):
            load = self.loads[side]
            y = LATERAL if side == "left" else -LATERAL
            cop_x = load.cop_x(threshold=1e-9)
            spans = [(int(round(a * rate)), min(n, int(round(b * rate)) + 1)) for a, b in self.contacts[side]]
            if plates == "per_foot":
                spans = [(0, n)]
            elif plates != "per_step":
                raise ValueError(f"plates {plates!r}; expected 'per_step' or 'per_foot'")
            for k, (a, b) in enumerate(spans):
                mask = np.zeros(n, dtype=bool)
                mask[a:b] = True
                force = np.zeros((n, 3))
                force[mask, 0] = load.force[mask, 0]
                force[mask, 2] = load.force[mask, 1]
                cop = np.full((n, 3), np.nan)
                loaded = mask & (np.abs(force[:, 2]) > 0)
                if not loaded.any():
                    continue
                cop[loaded] = np.column_stack([cop_x[loaded], np.full(loaded.sum(), y), np.zeros(loaded.sum())])
                if plates == "per_foot":
                    x0, x1 = float(np.nanmin(cop_x)) - 0.5, float(np.nanmax(cop_x)) + 0.5
                else:
                    xc = float(np.nanmedian(cop_x[loaded])) if loaded.any() else 0.0
                    x0, x1 = xc - 0.25, xc + 0.25
                corners = np.array([[x1, y + 0.1, 0], [x0, y + 0.1, 0], [x0, y - 0.1, 0], [x1, y - 0.1, 0]])
                fps.append(ForcePlate(force=force, cop=cop, free_moment=np.zeros((n, 3)), corners=corners,
                                      rate=rate, name=f"{side}_{k}"))
        return Trial(point_rate=rate, markers={k: v.copy() for k, v in self.markers.items()},
                     analog_rate=rate, force_plates=fps, events=list(self.events),
                     subject=Subject(mass=self.body.mass, height=self.body.height, name="gaitlab synth"),
                     provenance={"source": "gaitlab.synth.walk", "reader": "gaitlab.synth", "format": "synthetic",
                                 "config": self.config, "notes": []})


# ============================================================================ smooth processes
def _smooth_process(rng: np.random.Generator, t_knots: np.ndarray, scale: float, t: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cubic spline through N(0, scale) knots: value and two derivatives at ``t`` (zero if scale == 0)."""
    if scale == 0:
        z = np.zeros_like(t)
        return z, z.copy(), z.copy()
    s = CubicSpline(t_knots, rng.normal(0.0, scale, t_knots.size), bc_type="natural")
    return s(t), s(t, 1), s(t, 2)


def _stance_weights(u: np.ndarray) -> dict[str, np.ndarray]:
    """Share of the ground load per foot vs right-leg cycle fraction ``u`` (any real; periodic)."""
    u = np.mod(u, 1.0)

    def leg(v: np.ndarray) -> np.ndarray:  # v: fraction of this leg's own cycle
        w = np.zeros_like(v)
        w[(v >= DOUBLE_SUPPORT) & (v < 0.5)] = 1.0
        ramp_in = v < DOUBLE_SUPPORT                       # loading: 0 -> 1
        w[ramp_in] = 0.5 * (1 - np.cos(np.pi * v[ramp_in] / DOUBLE_SUPPORT))
        ramp_out = (v >= 0.5) & (v < TOE_OFF)               # unloading: 1 -> 0
        w[ramp_out] = 0.5 * (1 + np.cos(np.pi * (v[ramp_out] - 0.5) / DOUBLE_SUPPORT))
        return w

    return {"right": leg(u), "left": leg(np.mod(u - 0.5, 1.0))}


# ============================================================================ the walk
def _fit(y: np.ndarray, nh: int) -> np.ndarray:
    """Fourier coefficients ``[a0, a1, b1, ...]`` of one uniformly sampled period."""
    c = np.fft.rfft(y) / y.size
    out = [c[0].real]
    for k in range(1, nh + 1):
        out += [2 * c[k].real, -2 * c[k].imag]
    return np.array(out)


def _stance_progress(u: np.ndarray, shift: float) -> np.ndarray:
    """Fraction of this leg's stance elapsed (0 at heel strike, 1 at toe off; clipped outside stance)."""
    return np.clip(np.mod(u - shift, 1.0) / TOE_OFF, 0.0, 1.0)


def _smootherstep(s: np.ndarray) -> np.ndarray:
    """0 -> 1 on [0, 1] with zero first and second derivatives at both ends (clipped outside)."""
    s = np.clip(s, 0.0, 1.0)
    return s ** 3 * (10 - 15 * s + 6 * s * s)


def _down(theta: np.ndarray, length: float) -> np.ndarray:
    """(n, 2) lab vector of a segment of ``length`` pointing down its frame (proximal -> distal), world angle θ."""
    return length * np.column_stack([-np.sin(theta), -np.cos(theta)])


def _quintic(p0: float, v0: float, a0: float, p1: float, v1: float, a1: float, span: float, x: np.ndarray
             ) -> np.ndarray:
    """Quintic on [0, span] with the given value, slope and curvature at both ends, evaluated at ``x``."""
    T = span
    M = np.array([[1, 0, 0, 0, 0, 0], [0, 1, 0, 0, 0, 0], [0, 0, 2, 0, 0, 0],
                  [1, T, T ** 2, T ** 3, T ** 4, T ** 5], [0, 1, 2 * T, 3 * T ** 2, 4 * T ** 3, 5 * T ** 4],
                  [0, 0, 2, 6 * T, 12 * T ** 2, 20 * T ** 3]])
    c = np.linalg.solve(M, np.array([p0, v0, a0, p1, v1, a1], dtype=float))
    return sum(c[k] * x ** k for k in range(6))


def _spline(keypoints: list[tuple[float, float]]) -> CubicSpline:
    x = np.array([k[0] for k in keypoints]) / 100.0
    return CubicSpline(x, np.radians([k[1] for k in keypoints]), bc_type="periodic")


#: Half-width of the window (cycle fraction) around each heel strike where the pelvis path is blended smoothly:
#: the path carried by the trailing leg and by the leading one meet there with a kink.
HEEL_STRIKE_BLEND = 0.04


def _smooth_heel_strikes(pelvis: np.ndarray, u: np.ndarray, stride: float, h: float = HEEL_STRIKE_BLEND
                         ) -> np.ndarray:
    """Replace the pelvis path within ±h of u = 0 and 0.5 by quintics matching value, slope and curvature at ±h."""
    m = u.size
    out = pelvis.copy()
    ext = np.concatenate([pelvis - [stride, 0.0], pelvis, pelvis + [stride, 0.0]])  # three cycles, continuous x
    uu = np.concatenate([u - 1.0, u, u + 1.0])
    du = 1.0 / m
    k = int(round(h * m))
    for centre in (0.0, 0.5):
        i0 = m + int(round(centre * m))
        a, b = i0 - k, i0 + k
        for c in range(2):
            y = ext[:, c]
            v0, v1 = (y[a + 1] - y[a - 1]) / (2 * du), (y[b + 1] - y[b - 1]) / (2 * du)
            c0, c1 = (y[a + 1] - 2 * y[a] + y[a - 1]) / du ** 2, (y[b + 1] - 2 * y[b] + y[b - 1]) / du ** 2
            seg = _quintic(y[a], v0, c0, y[b], v1, c1, uu[b] - uu[a], uu[a:b + 1] - uu[a])
            idx = np.arange(a, b + 1) - m
            wrap = idx % m
            shift = np.where(idx < 0, -stride, np.where(idx >= m, stride, 0.0)) if c == 0 else 0.0
            out[wrap, c] = seg - shift
    return out


def cycle_design(body: Body, keypoints: dict[str, list[tuple[float, float]]] | None = None, *,
                 u_foot_flat: float = U_FOOT_FLAT, u_heel_off: float = U_HEEL_OFF, pivot_x: float = PIVOT_X,
                 clearance: float = SWING_CLEARANCE, m: int = DESIGN_SAMPLES) -> dict[str, Any]:
    """One symmetric gait cycle of the 7-link model with its feet rolling on the floor (exact, per sample).

    Right leg, cycle fraction ``u`` from right heel strike (left = the same half a cycle later):

    * hip angle: the design spline; knee: the design spline in single support and swing;
    * stance foot (0 <= u < 0.5): heel rocker (the foot turns about its heel point from the toe-up pitch the
      design curves give at heel strike to flat at ``u_foot_flat``, smootherstep), flat, heel rising about the
      pivot point (``pivot_x`` of the foot length) from ``u_heel_off`` as a cubic reaching, at 50 %, the pitch
      that closes the cycle (below); the ankle angle follows (shank angle - foot pitch) and the pelvis follows
      from the planted foot up the leg — no slip, sole on the floor;
    * double support (0.5 <= u < 0.6, the right leg trailing): the pelvis comes from the leading (left) foot;
      the right knee and ankle keep the right toe at its floor point (two-link inverse kinematics);
    * swing: the knee and ankle design splines plus the offset they had at toe off, faded out by 75 %.

    The stride length is what the stance leg covers in half a cycle (the pelvis at 50 % from the right foot
    equals the pelvis at 0 % from the left foot plus half a stride).  ``closure_z`` is the height mismatch of
    that match: the heel rise at 50 % is solved (secant) so that the height matches too (``closure_z`` ~ 0 m).

    Returns
    -------
    dict with ``u`` (m,), ``hip``, ``knee``, ``ankle`` (m,) rad (right leg), ``pelvis`` (m, 2) m (x, z of the
    hip point, x including the progression), ``stride_length`` m, ``closure_z`` m, ``clearance`` m (lowest
    sole point from 12 % to 75 % of swing), ``swing_min`` m (lowest after 2 % of swing), ``heel_rise_half`` rad.
    """
    kp = keypoints or DESIGN_KEYPOINTS
    params = body.parameters()
    Lt, Ls = params.thigh.length, params.shank.length
    pts = body.foot_points()
    heel, sole_toe = pts["heel_sole"], pts["toe_sole"]
    toe = np.array([pivot_x * body.foot_length, heel[1]])  # the point the foot rolls over in late stance
    u = np.arange(m) / m
    hip = _spline(kp["hip"])(u)
    knee = _spline(kp["knee"])(u)
    ank_design = _spline(kp["ankle"])(u)
    th_t = PITCH_MEAN - hip
    th_s = th_t + knee
    # --- stance foot pitch (toe down +) and planted-foot ankle over the first half cycle
    th_hs = th_s[0] - ank_design[0]
    rocker = u < u_foot_flat
    rising = u >= u_heel_off
    half = m // 2

    def stance(th_half: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        thf_ = np.zeros(m)
        thf_[rocker] = th_hs * (1 - _smootherstep(u[rocker] / u_foot_flat))
        thf_[rising] = th_half * ((u[rising] - u_heel_off) / (0.5 - u_heel_off)) ** 3
        ankle_pos = np.where(rising[:, None], (toe - heel) - rotate(thf_, toe), -rotate(thf_, heel))
        pel = ankle_pos - _down(th_s, Ls) - _down(th_t, Lt)
        return thf_, pel, 2 * pel[half - 1] - pel[half - 2] - pel[0]   # pelvis at u = 0.5 minus at u = 0

    # the heel rise reached at 50 % closes the cycle: pelvis height at 50 % (right foot) = at 0 % (left heel)
    a, b = 0.0, 0.3
    fa, fb = stance(a)[2][1], stance(b)[2][1]
    for _ in range(30):
        if abs(fb) < 1e-10 or fb == fa:
            break
        a, fa, b = b, fb, b - fb * (b - a) / (fb - fa)
        fb = stance(b)[2][1]
    thf, pelvis_r, end = stance(b)
    stride = 2.0 * float(end[0])
    pelvis = np.empty((m, 2))
    pelvis[:half] = pelvis_r[:half]
    pelvis[half:] = pelvis_r[: m - half] + [stride / 2, 0.0]
    pelvis = _smooth_heel_strikes(pelvis, u, stride)
    ankle = th_s - thf
    # --- double support: the right toe stays at its floor point
    ds = (u >= 0.5) & (u < TOE_OFF)
    target = np.array([toe[0] - heel[0], 0.0])
    knee_pt = pelvis[ds] + _down(th_t[ds], Lt)
    d = target - knee_pt
    dist = np.linalg.norm(d, axis=1)
    rho, gam = float(np.hypot(*toe)), float(np.arctan2(toe[1], toe[0]))
    if np.any(dist > Ls + rho):
        raise ValueError(f"double support: the trailing toe is out of reach by {float((dist - Ls - rho).max()):.4f} m")
    alpha = np.arccos(np.clip((Ls ** 2 + dist ** 2 - rho ** 2) / (2 * Ls * dist), -1, 1))
    branches = []
    for sign in (1.0, -1.0):  # the two two-link solutions; keep the one continuous with single support
        a1 = np.arctan2(d[:, 1], d[:, 0]) + sign * alpha
        ts_b = -np.pi / 2 - a1
        branches.append((abs(np.angle(np.exp(1j * (ts_b[0] - th_s[half - 1])))), a1))
    a1 = min(branches, key=lambda b_: b_[0])[1]
    ankle_pt = knee_pt + Ls * np.column_stack([np.cos(a1), np.sin(a1)])
    ts_ds = -np.pi / 2 - a1
    tf_ds = gam - np.arctan2(target[1] - ankle_pt[:, 1], target[0] - ankle_pt[:, 0])
    ts_ds = ts_ds + 2 * np.pi * np.round((th_s[half - 1] - ts_ds[0]) / (2 * np.pi))
    tf_ds = tf_ds + 2 * np.pi * np.round((thf[half - 1] - tf_ds[0]) / (2 * np.pi))
    knee[ds] = np.unwrap(ts_ds) - th_t[ds]
    ankle[ds] = np.unwrap(ts_ds) - np.unwrap(tf_ds)
    # --- swing: design curves plus the toe-off offset, faded out by 75 %; extra knee flexion (a smooth bump over
    # swing, its size solved by bisection) keeps the lowest sole point at least ``clearance`` above the floor
    # from 12 % to 75 % of swing (mid-swing; the foot comes down for heel strike after it)
    sw = u >= TOE_OFF
    j = int(np.argmax(sw))
    fade = 1 - _smootherstep((u[sw] - TOE_OFF) / 0.15)
    tau = (u[sw] - u[j - 1]) / (1.0 - u[j - 1])
    bump = 16.0 * tau ** 2 * (1 - tau) ** 2                        # peaks (1) at mid-swing
    dk = 2 * knee[j - 1] - knee[j - 2] - knee[j]
    da = 2 * ankle[j - 1] - ankle[j - 2] - ank_design[j]
    knee_sw = knee[sw] + dk * fade
    ankle[sw] = ank_design[sw] + da * fade
    inner = (tau > 0.12) & (tau < 0.75)

    def lowest(extra: float) -> float:
        tt_, ts_ = th_t[sw], th_t[sw] + knee_sw + extra * bump
        foot_ = pelvis[sw] + _down(tt_, Lt) + _down(ts_, Ls)
        z = np.min([foot_[:, 1] + rotate(ts_ - ankle[sw], pt)[:, 1] for pt in (heel, sole_toe)], axis=0)
        return float(z[inner].min())

    lo, hi = 0.0, 1.0
    if lowest(0.0) < clearance:
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if lowest(mid) < clearance else (lo, mid)
    knee[sw] = knee_sw + hi * bump if lowest(0.0) < clearance else knee_sw
    th_t = PITCH_MEAN - hip
    th_s = th_t + knee
    foot = pelvis + _down(th_t, Lt) + _down(th_s, Ls)
    sole = np.stack([foot + rotate(th_s - ankle, pt) for pt in (heel, sole_toe)])
    low_sw = sole[:, sw, 1].min(axis=0)
    swing_low = {"clearance": float(low_sw[inner].min()), "swing_min": float(low_sw[tau > 0.02].min())}
    return {"u": u, "hip": hip, "knee": knee, "ankle": ankle, "pelvis": pelvis, "stride_length": stride,
            "closure_z": float(end[1]), "heel_rise_half": float(b), **swing_low}


def _cop_targets(u: np.ndarray, heel: dict[str, np.ndarray], toe: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Designed COP x per foot (lab, m) from :data:`COP_PATH` and the sole's heel / toe x (NaN outside stance)."""
    xs, ys = np.array([k[0] for k in COP_PATH]), np.array([k[1] for k in COP_PATH])
    out = {}
    for side, shift in (("right", 0.0), ("left", 0.5)):
        v = np.mod(u - shift, 1.0)
        frac = np.interp(np.clip(v / TOE_OFF, 0.0, 1.0), xs, ys)
        out[side] = np.where(v < TOE_OFF, heel[side] + frac * (toe[side] - heel[side]), np.nan)
    return out


def _sole_x(model: SagittalModel, body: Body, fk: dict[str, np.ndarray]) -> tuple[dict, dict]:
    pts = body.foot_points()
    heel = {s: fk[f"{s[0]}_ankle"][:, 0] + rotate(fk[f"theta_{s[0]}_foot"], pts["heel_sole"])[:, 0]
            for s in ("left", "right")}
    toe = {s: fk[f"{s[0]}_ankle"][:, 0] + rotate(fk[f"theta_{s[0]}_foot"], pts["toe_sole"])[:, 0]
           for s in ("left", "right")}
    return heel, toe


def _cop_steering(model: SagittalModel, body: Body, coefs: dict[str, np.ndarray], pel: dict[str, np.ndarray],
                  stride: float, stride_time: float) -> tuple[np.ndarray, float]:
    """Fourier coefficients (phase) of the extra pelvis x oscillation ξ that puts the whole-body COP on the
    designed path (load-weighted :data:`COP_PATH` of the feet on the floor), on the mean cycle.

    A horizontal acceleration ξ̈ of the whole configuration shifts the COP relative to the configuration by
    exactly ``-z_com M ξ̈ / F_z``, so ``ξ̈ = (c0 - d - δ) F_z / (M z_com)`` with ``c0`` the COP of the motion
    without ξ, ``d`` the designed one and δ the constant that makes ξ̈ zero-mean; fitted with
    :data:`PELVIS_X_HARMONICS` harmonics and integrated analytically.  The feet translate with ξ (a few cm of
    slip), their height contact is untouched.  Returns the coefficients and δ (m: the COP lies δ ahead of the
    designed path on average — the mean COP is where the kinematics put the body's weight).
    """
    from gaitlab.dynamics import rnea_batch

    m = 512
    u = np.arange(m) / m
    phi = 2 * np.pi * u
    w_phi = 2 * np.pi / stride_time
    q = np.zeros((m, model.nq))
    qd = np.zeros_like(q)
    qdd = np.zeros_like(q)
    cols = [(model.index(f"{side[0]}_{j}"), coefs[j], shift)
            for side, shift in (("right", 0.0), ("left", np.pi)) for j in ("hip", "knee", "ankle")]
    cols += [(1, pel["z"], 0.0), (0, pel["x"], 0.0)]
    for i, coef, shift in cols:
        y, d1, d2 = fourier_eval(coef, phi - shift)
        q[:, i], qd[:, i], qdd[:, i] = y, d1 * w_phi, d2 * w_phi ** 2
    q[:, 0] += stride * u
    qd[:, 0] += stride / stride_time
    q[:, 2] = PITCH_MEAN
    Fx, Fz, Mp = rnea_batch(model, q, qd, qdd)[:, :3].T
    c0 = -(Mp + q[:, 1] * Fx - q[:, 0] * Fz) / Fz
    fk = model.forward_kinematics(q)
    heel, toe = _sole_x(model, body, fk)
    target = _cop_targets(u, heel, toe)
    w = _stance_weights(u)
    d = sum(np.nan_to_num(target[s]) * w[s] for s in ("left", "right"))
    masses = [model.params.hat.mass] + [model.params.segment(sd, g).mass for sd in ("left", "right")
                                        for g in ("thigh", "shank", "foot")]
    zs = [fk["hat_com"][:, 1]] + [fk[f"{sd[0]}_{g}_com"][:, 1] for sd in ("left", "right")
                                  for g in ("thigh", "shank", "foot")]
    M = sum(masses)
    z_com = sum(mi * zi for mi, zi in zip(masses, zs, strict=True)) / M
    gain = Fz / (M * z_com)
    delta = float(np.mean((c0 - d) * gain) / np.mean(gain))
    acc = _fit((c0 - d - delta) * gain, PELVIS_X_HARMONICS)
    xi = np.zeros_like(acc)                      # integrate twice: harmonic k divided by -(k ω)²
    for k in range(1, PELVIS_X_HARMONICS + 1):
        xi[2 * k - 1: 2 * k + 1] = acc[2 * k - 1: 2 * k + 1] / -(k * w_phi) ** 2
    return xi, delta


def walk(n_strides: int = 3, variability: float = 0.0, seed: int = 0, *, rate: float = 100.0,
         stride_time: float = 1.1, body: Body | None = None, lead_in: float = 0.3, sway: float = 0.0) -> SynthWalk:
    """Generate a synthetic walk with exact ground truth.

    Parameters
    ----------
    n_strides
        Number of full right-leg strides (right heel strike to right heel strike) recorded.
    variability
        Stride-to-stride variability: relative SD of stride frequency and of every curve's gain;
        offsets vary with SD ``variability * 0.05`` rad.  0 -> perfectly periodic.
    seed
        Random seed (used only when ``variability > 0``).
    rate
        Sampling rate, Hz.
    stride_time
        Mean stride duration, s.
    body
        Subject (default 70 kg, 1.75 m).
    lead_in
        Recorded time before the first right heel strike, s (the record starts mid-swing of the right leg).
    sway
        Amplitude of the mediolateral pelvis / trunk sway, m (towards the stance leg, once per stride; its
        amplitude varies with ``variability``).  Markers only (the model is sagittal); 0 keeps every marker's
        Y constant.

    Returns
    -------
    SynthWalk
    """
    if not (np.isfinite(sway) and 0.0 <= sway <= 0.2):
        raise InputError(None, f"sway {sway!r} m; expected 0 to 0.2 m", field="sway")
    if n_strides < 1 or not np.isfinite(variability) or variability < 0 or rate <= 0 or stride_time <= 0:
        raise InputError(None, f"n_strides {n_strides}, variability {variability}, rate {rate}, stride_time "
                         f"{stride_time}; expected n_strides >= 1, variability >= 0, rate > 0, stride_time > 0",
                         field="walk")
    body = body or Body()
    model = build_model(body.parameters())
    design = cycle_design(body)
    L = design["stride_length"]
    coefs = {j: _fit(design[j], N_HARMONICS) for j in ("hip", "knee", "ankle")}
    pel = {"z": _fit(design["pelvis"][:, 1], PELVIS_HARMONICS),
           "x": _fit(design["pelvis"][:, 0] - L * design["u"], PELVIS_HARMONICS)}
    xi, cop_shift = _cop_steering(model, body, coefs, pel, L, stride_time)
    pel["x"] = np.concatenate([pel["x"], np.zeros(max(0, xi.size - pel["x"].size))])[: max(xi.size, pel["x"].size)]
    pel["x"][: xi.size] += xi
    rng = np.random.default_rng(seed)
    duration = lead_in + n_strides * stride_time + 0.5 * stride_time
    n = int(np.floor(duration * rate)) + 1
    t = np.arange(n) / rate
    knots = np.arange(-2, n_strides + 4) * stride_time + lead_in
    # phase: φ = 2π ∫ f, f = f0 (1 + var s_f)
    f0 = 1.0 / stride_time
    if variability > 0:
        fs = CubicSpline(knots, f0 * (1 + rng.normal(0, variability, knots.size)), bc_type="natural")
        anti = fs.antiderivative()
        cyc = anti(t) - anti(lead_in)
        f, fd = fs(t), fs(t, 1)
    else:
        cyc = (t - lead_in) * f0
        f, fd = np.full(n, f0), np.zeros(n)
    phi, phid, phidd = 2 * np.pi * cyc, 2 * np.pi * f, 2 * np.pi * fd
    q = np.zeros((n, model.nq))
    qd = np.zeros_like(q)
    qdd = np.zeros_like(q)

    def modulated(coef: np.ndarray, shift: float, offset_scale: float) -> tuple[np.ndarray, ...]:
        B, B1, B2 = fourier_eval(coef, phi - shift)
        mean = coef[0]
        g, gd, gdd = _smooth_process(rng, knots, variability, t)
        g = g + 1.0
        o, od, odd = _smooth_process(rng, knots, variability * offset_scale, t)
        val = mean + g * (B - mean) + o
        vel = gd * (B - mean) + g * B1 * phid + od
        acc = gdd * (B - mean) + 2 * gd * B1 * phid + g * (B2 * phid ** 2 + B1 * phidd) + odd
        return val, vel, acc

    for side, shift in (("right", 0.0), ("left", np.pi)):
        for joint in ("hip", "knee", "ankle"):
            i = model.index(f"{side[0]}_{joint}")
            q[:, i], qd[:, i], qdd[:, i] = modulated(coefs[joint], shift, 0.05)
    pitch_coef = np.array([PITCH_MEAN, 0.0, 0.0])
    q[:, 2], qd[:, 2], qdd[:, 2] = modulated(pitch_coef, 0.0, 0.02)
    q[:, 1], qd[:, 1], qdd[:, 1] = modulated(pel["z"], 0.0, 0.005)
    xo, xod, xodd = modulated(pel["x"], 0.0, 0.0)
    # horizontal: stride length per cycle advanced with the phase, plus the designed oscillation (the first
    # right heel strike is at x = 0)
    q[:, 0] = L * cyc + xo
    qd[:, 0] = L * phid / (2 * np.pi) + xod
    qdd[:, 0] = L * phidd / (2 * np.pi) + xodd
    # mediolateral sway of the pelvis and trunk (markers only; the model is sagittal): towards the stance leg
    sway_y = np.zeros(n)
    if sway:
        g_sway = 1.0 + _smooth_process(rng, knots, variability, t)[0]
        sway_y = -sway * g_sway * np.sin(phi)

    # ground reaction from whole-body dynamics
    from gaitlab.dynamics import rnea_batch

    base = rnea_batch(model, q, qd, qdd)[:, :3]
    Fx, Fz, Mp = base[:, 0], base[:, 1], base[:, 2]
    if np.any(Fz <= 0):
        raise RuntimeError("synthetic walk needs a negative ground pull (vertical GRF <= 0); "
                           "reduce the stride frequency")
    Mo = Mp + q[:, 1] * Fx - q[:, 0] * Fz
    x_tot = -Mo / Fz
    w = _stance_weights(cyc)
    fk = model.forward_kinematics(q)
    pts = body.foot_points()
    heel, toe = _sole_x(model, body, fk)
    u = np.mod(cyc, 1.0)
    # each loaded foot's COP on its designed path, all shifted by the same residual so that the force-weighted
    # mean is exactly the whole-body COP (the steering is a truncated Fourier series)
    target = _cop_targets(u, heel, toe)
    wsum = w["left"] + w["right"]
    designed = sum(np.nan_to_num(target[s]) * w[s] for s in ("left", "right")) / wsum
    cop = {s: np.where(w[s] > 0, np.nan_to_num(target[s]), x_tot) + (x_tot - designed) for s in ("left", "right")}
    loads = {}
    for s in ("left", "right"):
        fx, fz = w[s] * Fx, w[s] * Fz
        loads[s] = FootLoad(force=np.column_stack([fx, fz]), moment=-cop[s] * fz)
    truth_tau = rnea_loop(model, q, qd, qdd, loads)
    truth = IDResult(time=t, coordinate_names=model.coordinate_names, q=q, qd=qd, qdd=qdd, tau=truth_tau,
                     legs=model.legs, body_mass=body.mass, meta={"route": "pinocchio.rnea with fext, per frame"})

    # markers
    markers: dict[str, np.ndarray] = {}

    def put(name: str, xz: np.ndarray, y: float | np.ndarray) -> None:
        markers[name] = np.column_stack([xz[:, 0], np.broadcast_to(y, (n,)), xz[:, 1]])

    hat_len = model.params.hat.length
    pelvis = fk["pelvis"]
    for side in ("left", "right"):
        s, S = side[0], side[0].upper()
        y = LATERAL if side == "left" else -LATERAL
        put(f"{S}SHO", pelvis + rotate(q[:, 2], np.array([0.0, hat_len])), 1.8 * y + sway_y)
        put(f"{S}GTRO", pelvis, 1.6 * y + sway_y)
        put(f"{S}LEK", fk[f"{s}_knee"], 1.4 * y + 0.5 * sway_y)
        put(f"{S}LM", fk[f"{s}_ankle"], 1.3 * y)
        for k in ("HEE", "MT5", "TOE"):
            put(f"{S}{k}", fk[f"{s}_ankle"] + rotate(fk[f"theta_{s}_foot"], pts[k]), (1.5 if k == "MT5" else 1.0) * y)
        put(f"{S}ASI", pelvis + rotate(q[:, 2], np.array([0.12, 0.08])), 1.4 * y + sway_y)
        put(f"{S}PSI", pelvis + rotate(q[:, 2], np.array([-0.08, 0.12])), 0.5 * y + sway_y)

    # events and contacts from the phase
    contacts: dict[str, list[tuple[float, float]]] = {"left": [], "right": []}
    events: list[Event] = []

    def crossing(target: float) -> float | None:
        if target < cyc[0] or target > cyc[-1]:
            return None
        return float(np.interp(target, cyc, t))

    k_lo, k_hi = int(np.floor(cyc[0])) - 1, int(np.ceil(cyc[-1])) + 1
    for side, shift in (("right", 0.0), ("left", 0.5)):
        for k in range(k_lo, k_hi):
            hs, to = crossing(k + shift), crossing(k + shift + TOE_OFF)
            if hs is not None:
                events.append(Event("Foot Strike", side, hs, "synth"))
            if to is not None:
                events.append(Event("Foot Off", side, to, "synth"))
            if hs is not None or to is not None:
                a = hs if hs is not None else float(t[0])
                b = to if to is not None else float(t[-1])
                if b > a:
                    contacts[side].append((a, b))
    events.sort(key=lambda e: e.time)
    config = {"n_strides": n_strides, "variability": variability, "seed": seed, "rate": rate,
              "stride_time": stride_time, "lead_in": lead_in, "body_mass": body.mass, "height": body.height,
              "stride_length": L, "n_harmonics": N_HARMONICS, "sway": sway, "cop_shift": cop_shift,
              "double_support_rule": "raised-cosine force split; each foot's COP on its designed path, both shifted by "
                                     "the residual so the force-weighted mean is the whole-body COP"}
    return SynthWalk(time=t, model=model, q=q, qd=qd, qdd=qdd, loads=loads, truth=truth, markers=markers,
                     events=events, contacts=contacts, body=body, config=config)


def check(walk_: SynthWalk) -> dict[str, float]:
    """Self-check: max |batched ID - truth| (N·m) and max |base residual| (N, N·m) of a walk."""
    res = inverse_dynamics(walk_.model, walk_.q, walk_.qd, walk_.qdd, walk_.loads)
    joints = [walk_.model.index(k) for k in res.keys()]
    return {"max_moment_error": float(np.abs(res.tau[:, joints] - walk_.truth.tau[:, joints]).max()),
            "max_base_residual": float(np.abs(res.base_residual).max())}


def write_demo(directory: str | Path, n_strides: int = 3) -> dict[str, Any]:
    """Write the embedded demo trial: ``walk.c3d`` plus ``truth.csv`` (generating moments) into ``directory``."""
    import pandas as pd

    from gaitlab.io.atomic import write_csv, write_json
    from gaitlab.io.c3d import write_c3d

    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    w = walk(n_strides=n_strides)
    write_c3d(w.to_trial("per_step"), d / "walk.c3d")
    cols = {"time": w.time}
    for k in w.truth.keys():
        cols[f"{k}_angle"] = w.truth.angle[k]
        cols[f"{k}_moment"] = w.truth.moment[k]
    write_csv(d / "truth.csv", pd.DataFrame(cols))
    info = {"config": w.config, "check": check(w), "files": ["walk.c3d", "truth.csv"]}
    write_json(d / "synth.json", info)
    return info


def main(argv: list[str] | None = None) -> None:
    """``python -m gaitlab.synth --out data/demo [--strides 3]``: regenerate the demo trial."""
    ap = argparse.ArgumentParser(prog="python -m gaitlab.synth", description=main.__doc__)
    ap.add_argument("--out", default="data/demo")
    ap.add_argument("--strides", type=int, default=3)
    args = ap.parse_args(argv)
    try:
        info = write_demo(args.out, args.strides)
    except InputError as exc:  # e.g. too many strides for one C3D's events
        raise SystemExit(f"gaitlab.synth: error: {exc}") from None
    print(f"wrote {args.out}: {info['files']}; check {info['check']}")


if __name__ == "__main__":  # pragma: no cover
    main()
