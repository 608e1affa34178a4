"""Synthetic walking with exact ground truth for the sagittal model.

:func:`walk` builds a dynamically consistent walk of the 7-link model:

1. **Joint angles** — smooth periodic curves in the gait phase ``φ``: a 6-harmonic Fourier
   series fitted to a periodic cubic spline through design keypoints (:data:`DESIGN_KEYPOINTS`,
   typical sagittal gait shapes chosen for this generator — design values, not data).  The left
   leg runs the same curves half a cycle later.
2. **Pelvis** — height and horizontal motion chosen (once, on the mean gait) so the stance foot's
   lowest sole point stays on the floor and does not slide on average; also a Fourier series in φ.
3. **Variability** (``variability > 0``, seeded) — stride frequency, curve gains and offsets of
   every coordinate follow smooth random processes (cubic splines through one random knot per
   stride), so q, q̇, q̈ stay exact and continuous.
4. **Ground reaction** — the whole-body dynamics (Pinocchio RNEA with no external load) give the
   wrench the ground must supply.  Single support: all of it on the stance foot, COP where the
   moment balance puts it on the floor (``x = -M_o / F_z``).  Double support: forces split by a
   raised-cosine weight ``w`` (trailing foot 1 -> 0 across double support); COPs
   ``x_trail = x + (1 - w) d``, ``x_lead = x - w d`` with ``d`` the distance from the leading
   heel to the trailing toe, so the force-weighted mean COP is the whole-body one (exact).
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

#: Design keypoints of the generator's joint-angle curves: (% gait cycle from heel strike, degrees),
#: hip flexion +, knee flexion +, ankle dorsiflexion +.  Shapes typical of level walking, chosen
#: for this generator (not measured data); the curves are the 6-harmonic fit through them.
DESIGN_KEYPOINTS: dict[str, list[tuple[float, float]]] = {
    "hip": [(0, 20), (10, 18), (30, 5), (50, -10), (60, -2), (75, 18), (87, 25), (100, 20)],
    "knee": [(0, 4), (15, 18), (40, 8), (50, 20), (60, 40), (73, 62), (88, 22), (100, 4)],
    "ankle": [(0, 0), (7, -6), (30, 6), (47, 10), (62, -17), (75, -3), (90, 1), (100, 0)],
}
#: Trunk pitch (forward lean +), design: mean and amplitude of its twice-per-stride oscillation, rad.
PITCH_MEAN, PITCH_AMP = 0.05, 0.015
N_HARMONICS = 6
#: Harmonics kept in the pelvis height / horizontal oscillation (<= 4 per stride keeps their
#: accelerations physiological, a few m/s²).
PELVIS_HARMONICS = 4
#: Harmonics of the pelvis horizontal acceleration that steers the COP along the foot.
PELVIS_X_HARMONICS = 8
#: Gait timing as fractions of the right-leg cycle from right heel strike: toe off of each foot
#: (stance 60 %) and the double-support duration (10 %).
TOE_OFF, DOUBLE_SUPPORT = 0.60, 0.10
#: Foot sole geometry in the foot frame as fractions of foot length: heel, toe and 5th metatarsal x.
HEEL_X, TOE_X, MT5_X = -0.25, 0.75, 0.55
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


def _pelvis_design(model: SagittalModel, body: Body, coefs: dict[str, np.ndarray],
                   stride_time: float) -> dict[str, Any]:
    """Pelvis height and horizontal oscillation (Fourier in φ) of the mean gait, and the stride length.

    Height: the lowest sole point of the loaded feet on the floor (in double support the foot that
    needs the higher pelvis, so no sole goes through the floor before the Fourier smoothing).
    Stride length: the mean speed at which the stance foot's contact point does not slide.
    Horizontal oscillation: a horizontal acceleration ``ẍ`` of the whole configuration shifts the COP
    by ``-z_com M ẍ / F_z`` and a translation ``x`` by ``x``, both exactly; so the ``ẍ`` that puts the
    whole-body COP on the designed path (heel -> toe under each stance foot, load-weighted in double
    support, shifted by a constant ``δ`` that makes ``ẍ`` zero-mean) is explicit:
    ``ẍ = (c0 - d - δ) F_z / (M z_com)`` with ``c0`` the COP of the motion without ``x``.
    """
    from gaitlab.dynamics import rnea_batch

    m = 512
    u = np.arange(m) / m
    phi = 2 * np.pi * u
    w_phi = 2 * np.pi / stride_time
    q = np.zeros((m, model.nq))
    qd = np.zeros_like(q)
    qdd = np.zeros_like(q)
    pitch = np.array([PITCH_MEAN, 0.0, 0.0, PITCH_AMP, 0.0])
    cols = [(2, pitch, 0.0)] + [(model.index(f"{side[0]}_{j}"), coefs[j], shift)
                                for side, shift in (("right", 0.0), ("left", np.pi)) for j in ("hip", "knee", "ankle")]
    for i, coef, shift in cols:
        y, d1, d2 = fourier_eval(coef, phi - shift)
        q[:, i], qd[:, i], qdd[:, i] = y, d1 * w_phi, d2 * w_phi ** 2
    fk = model.forward_kinematics(q)
    pts = body.foot_points()
    w = _stance_weights(u)
    height = np.zeros(m)
    dx = np.zeros(m)
    d_rel = np.zeros(m)
    for side, shift in (("left", 0.5), ("right", 0.0)):
        s = side[0]
        th = fk[f"theta_{s}_foot"]
        sole = np.stack([fk[f"{s}_ankle"] + rotate(th, pts[k]) for k in ("heel_sole", "toe_sole")])
        low = np.argmin(sole[:, :, 1], axis=0)
        contact = sole[low, np.arange(m)]            # lowest sole point relative to the pelvis
        height = np.maximum(height, np.where(w[side] > 0, -contact[:, 1], 0.0))
        # the pelvis moves opposite to the velocity (d/du) of the material sole point in contact
        vel = np.stack([np.gradient(np.concatenate([p[-2:, 0], p[:, 0], p[:2, 0]]), 1.0 / m)[2:-2] for p in sole])
        dx += w[side] * -vel[low, np.arange(m)]
        prog = _stance_progress(u, shift)
        d_rel += w[side] * (sole[0, :, 0] + (0.1 + 0.8 * prog) * (sole[1, :, 0] - sole[0, :, 0]))
    stride = float(np.mean(dx))                      # m per cycle
    z_coef = _fit(height, PELVIS_HARMONICS)
    q[:, 1], d1, d2 = fourier_eval(z_coef, phi)
    qd[:, 1], qdd[:, 1] = d1 * w_phi, d2 * w_phi ** 2
    base = rnea_batch(model, q, qd, qdd)[:, :3]
    Fx, Fz, Mp = base.T
    c0 = -(Mp + q[:, 1] * Fx) / Fz                   # COP with x = 0 (M_o = M_p + z Fx - x Fz)
    fk = model.forward_kinematics(q)
    masses = [model.params.hat.mass] + [model.params.segment(sd, g).mass for sd in ("left", "right")
                                        for g in ("thigh", "shank", "foot")]
    zs = [fk["hat_com"][:, 1]] + [fk[f"{sd[0]}_{g}_com"][:, 1] for sd in ("left", "right")
                                  for g in ("thigh", "shank", "foot")]
    M = sum(masses)
    z_com = sum(mi * zi for mi, zi in zip(masses, zs, strict=True)) / M
    gain = Fz / (M * z_com)
    delta = float(np.mean((c0 - d_rel) * gain) / np.mean(gain))
    xdd = (c0 - d_rel - delta) * gain                # m/s², zero mean
    acc = _fit(xdd, PELVIS_X_HARMONICS)
    x_coef = np.zeros_like(acc)                      # integrate twice: harmonic k divided by -(k ω)²
    for k in range(1, PELVIS_X_HARMONICS + 1):
        x_coef[2 * k - 1: 2 * k + 1] = acc[2 * k - 1: 2 * k + 1] / -(k * w_phi) ** 2
    return {"z": z_coef, "x": x_coef, "stride_length": stride, "cop_shift": delta}


def walk(n_strides: int = 3, variability: float = 0.0, seed: int = 0, *, rate: float = 100.0,
         stride_time: float = 1.1, body: Body | None = None, lead_in: float = 0.3) -> SynthWalk:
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

    Returns
    -------
    SynthWalk
    """
    if n_strides < 1 or not np.isfinite(variability) or variability < 0 or rate <= 0 or stride_time <= 0:
        raise InputError(None, f"n_strides {n_strides}, variability {variability}, rate {rate}, stride_time "
                         f"{stride_time}; expected n_strides >= 1, variability >= 0, rate > 0, stride_time > 0",
                         field="walk")
    body = body or Body()
    model = build_model(body.parameters())
    coefs = {j: fourier_fit(k) for j, k in DESIGN_KEYPOINTS.items()}
    pel = _pelvis_design(model, body, coefs, stride_time)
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
    pitch_coef = np.array([PITCH_MEAN, 0.0, 0.0, PITCH_AMP, 0.0])
    q[:, 2], qd[:, 2], qdd[:, 2] = modulated(pitch_coef, 0.0, 0.02)
    q[:, 1], qd[:, 1], qdd[:, 1] = modulated(pel["z"], 0.0, 0.005)
    xo, xod, xodd = modulated(pel["x"], 0.0, 0.0)
    # horizontal: stride length per cycle advanced with the phase, plus the oscillation
    L = pel["stride_length"]
    q[:, 0] = L * cyc + xo - pel["x"][0]
    qd[:, 0] = L * phid / (2 * np.pi) + xod
    qdd[:, 0] = L * phidd / (2 * np.pi) + xodd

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
    heel = {s: fk[f"{s[0]}_ankle"][:, 0] + rotate(fk[f"theta_{s[0]}_foot"], pts["heel_sole"])[:, 0]
            for s in ("left", "right")}
    toe = {s: fk[f"{s[0]}_ankle"][:, 0] + rotate(fk[f"theta_{s[0]}_foot"], pts["toe_sole"])[:, 0]
           for s in ("left", "right")}
    u = np.mod(cyc, 1.0)
    # trailing foot during each double support: left in [0, DS), right in [0.5, 0.5 + DS)
    cop = {s: x_tot.copy() for s in ("left", "right")}
    ds1 = u < DOUBLE_SUPPORT
    ds2 = (u >= 0.5) & (u < 0.5 + DOUBLE_SUPPORT)
    for ds, trail, lead in ((ds1, "left", "right"), (ds2, "right", "left")):
        wt = w[trail][ds]
        d = toe[trail][ds] - heel[lead][ds]
        cop[trail][ds] = x_tot[ds] + (1 - wt) * d
        cop[lead][ds] = x_tot[ds] - wt * d
    loads = {}
    for s in ("left", "right"):
        fx, fz = w[s] * Fx, w[s] * Fz
        loads[s] = FootLoad(force=np.column_stack([fx, fz]), moment=-cop[s] * fz)
    truth_tau = rnea_loop(model, q, qd, qdd, loads)
    truth = IDResult(time=t, coordinate_names=model.coordinate_names, q=q, qd=qd, qdd=qdd, tau=truth_tau,
                     legs=model.legs, body_mass=body.mass, meta={"route": "pinocchio.rnea with fext, per frame"})

    # markers
    markers: dict[str, np.ndarray] = {}

    def put(name: str, xz: np.ndarray, y: float) -> None:
        markers[name] = np.column_stack([xz[:, 0], np.full(n, y), xz[:, 1]])

    hat_len = model.params.hat.length
    pelvis = fk["pelvis"]
    for side in ("left", "right"):
        s, S = side[0], side[0].upper()
        y = LATERAL if side == "left" else -LATERAL
        put(f"{S}SHO", pelvis + rotate(q[:, 2], np.array([0.0, hat_len])), 1.8 * y)
        put(f"{S}GTRO", pelvis, 1.6 * y)
        put(f"{S}LEK", fk[f"{s}_knee"], 1.4 * y)
        put(f"{S}LM", fk[f"{s}_ankle"], 1.3 * y)
        for k in ("HEE", "MT5", "TOE"):
            put(f"{S}{k}", fk[f"{s}_ankle"] + rotate(fk[f"theta_{s}_foot"], pts[k]), (1.5 if k == "MT5" else 1.0) * y)
        put(f"{S}ASI", pelvis + rotate(q[:, 2], np.array([0.12, 0.08])), 1.4 * y)
        put(f"{S}PSI", pelvis + rotate(q[:, 2], np.array([-0.08, 0.12])), 0.5 * y)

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
              "stride_length": pel["stride_length"], "n_harmonics": N_HARMONICS,
              "double_support_rule": "raised-cosine force split; COPs offset by the heel-toe distance so the "
                                     "force-weighted mean is the whole-body COP"}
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
    info = write_demo(args.out, args.strides)
    print(f"wrote {args.out}: {info['files']}; check {info['check']}")


if __name__ == "__main__":  # pragma: no cover
    main()
