"""Sagittal-plane kinematics from markers (and from OpenSim IK coordinates).

Pure functions: arrays in, arrays out; SI units; gaitlab lab frame (X = progression,
Y = left, Z = up).  The output, :class:`SagittalKinematics`, carries what the sagittal
7-link model of :mod:`gaitlab.model.sagittal` needs: ``q`` in that model's coordinate
order (:meth:`SagittalKinematics.to_q`), segment lengths measured on the trial, joint
centres, foot points for assigning force-plate contacts.

Conventions
-----------
Viewed from the subject's **left** (+Y, towards -Y) X points to the viewer's left and Z up;
the figure in ``docs/methods/kinematics.md`` is drawn that way::

            Z (up)
            ^     pitch > 0: trunk / pelvis lean forward
            |
     X  <---o  Y (left, towards the viewer)

* **Segment angle** ``φ`` (:attr:`SagittalKinematics.segment_angles`): absolute angle of the
  segment's long axis in the X–Z plane, measured from +X, positive as a right-handed
  rotation about +Y — counter-clockwise when viewed from the subject's left (+Y):
  ``φ = atan2(-Δz, Δx)``.  A foot pointing forward has φ = 0, a thigh or shank pointing
  down (proximal -> distal) φ = +90°, the trunk pointing up (hip -> shoulder) φ = -90°.
  Long axes: thigh hip -> knee, shank knee -> ankle, foot heel -> toe (the marker line),
  HAT hip -> shoulder / rib / C7, pelvis posterior -> anterior (mid-PSIS -> mid-ASIS).
* **Model angle** ``θ`` (the sagittal model's segment frame rotation about +Y): the same
  rotation measured from the neutral pose — ``θ = φ - 90°`` (thigh, shank), ``θ = φ + 90°``
  (HAT), ``θ = φ`` (foot, pelvis).
* **Joint angles** (:attr:`SagittalKinematics.joint_angles`), rad: hip flexion +,
  knee flexion +, ankle dorsiflexion +::

      hip   = pitch   - θ_thigh      (thigh forward of the trunk / pelvis axis: flexion)
      knee  = θ_shank - θ_thigh      (shank behind the thigh line: flexion)
      ankle = θ_shank - θ_foot - foot_offset

  Anatomical neutral: hip 0 when the thigh is parallel to the HAT (or perpendicular to the
  pelvis' PSIS -> ASIS line when the pelvis gives the pitch), knee 0 when thigh and shank
  are collinear, **ankle 0 when the foot's marker line (heel -> toe) is perpendicular to
  the shank**, minus ``foot_offset`` (default 0).  A static / standing offset is applied by
  passing ``foot_offset`` = the ankle angle measured in standing (:func:`neutral_offsets`),
  or the lab's own static offset (e.g. Plug-in Gait ``PROCESSING:*StaticPlantFlex``).
* ``pitch`` (the model's base rotation): from the trunk markers when present
  (``pitch_from="trunk"``) — the HAT frame —, otherwise (or with ``pitch_from="pelvis"``)
  from the pelvis markers, in which case the hip angle is relative to the pelvis as in
  Plug-in Gait and OpenSim.

Joint centres per marker set (sagittal projection = the (x, z) of the 3-D point after the
progression rotation):

==========  ==================================  ===========  =================  ============
set         hip                                  knee         ankle              foot (heel, toe)
==========  ==================================  ===========  =================  ============
winter      RHIP (greater trochanter)            RKNE         RANK               RHEE, RTOE (+RMT5)
leg2d       RGTRO                                RLEK         RLM                RHEE, RMT5
pig         regression on ASIS/PSIS (or SACR)    KNE [1]_     ANK [1]_           HEE, TOE
isb         regression on IAS / IPS              FLE–FME mid  FAL–TAM mid        FCC, FM1–FM5 mid
==========  ==================================  ===========  =================  ============

HAT markers: winter RRIB, leg2d RSHO, pig C7 (if present), isb CV7.

.. [1] Plug-in Gait chord function when ``joint_widths`` are given; the midpoint with the
   medial ``KNE_2`` / ``ANK_2`` markers when present (Helen Hayes + medial markers, as in
   btkdata/others/Gait.c3d); the lateral marker otherwise.  Sacral marker SACR or VSAC,
   shank wand TIB or SHA.

Hip joint centre regressions (pelvis frame: origin mid-ASIS, X anterior in the ASIS–PSIS
plane, Y left along RASI -> LASI, Z up; mm):

* Harrington et al. 2007 (default; markers only): :data:`HARRINGTON_2007`.
* Davis et al. 1991 (Plug-in Gait's; needs leg length, ASIS–trochanter distance, marker
  radius): :data:`DAVIS_1991_THETA_RAD`, :data:`DAVIS_1991_BETA_RAD`, :func:`hjc_davis`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from gaitlab import markersets
from gaitlab.calibration import score_centre
from gaitlab.errors import InputError
from gaitlab.model.anthropometry import WINTER_HEIGHT_FRACTIONS, segment_parameters
from gaitlab.model.presets import MARKER_SLIDING, PIG_SLIDING, Preset
from gaitlab.model.sagittal import SagittalModel, build_model, chain_coordinates
from gaitlab.signal import (
    butter_lowpass,
    derivative,
    fill_gaps,
    find_gaps,
    leg2d_filter,
    residual_cutoff,
    unwrap,
)

SIDES = ("left", "right")
JOINTS = ("hip", "knee", "ankle")

#: Harrington, Zavatsky, Lawson, Yuan & Theologis (2007), "Prediction of the hip joint centre
#: in adults, children, and patients with cerebral palsy based on magnetic resonance imaging",
#: J. Biomech. 40:595–602, regression on pelvic width PW (inter-ASIS distance) and pelvic
#: depth PD (mid-ASIS to mid-PSIS distance), mm, ISB pelvis frame
#: (x anterior, y superior, z lateral): x = -0.24 PD - 9.9, y = -0.30 PW - 10.9,
#: z = 0.33 PW + 7.3.  Stored as (coefficient, intercept_mm) per axis.
HARRINGTON_2007 = {"anterior": ("PD", -0.24, -9.9), "superior": ("PW", -0.30, -10.9),
                   "lateral": ("PW", 0.33, 7.3)}

#: Davis, Õunpuu, Tyburski & Gage (1991), "A gait analysis data collection and reduction
#: technique", Hum. Mov. Sci. 10:575–587: hip centre on a line at θ = 28.4° (from the
#: sagittal plane) and β = 18° (pelvis frame), at distance C = 0.115 · leg length - 15.3 mm.
DAVIS_1991_THETA_RAD = np.deg2rad(28.4)
DAVIS_1991_BETA_RAD = np.deg2rad(18.0)
#: Davis et al. 1991: C = 0.115 · leg length − 15.3 (mm).
DAVIS_1991_C = (0.115, -15.3)
#: Davis et al. 1991: ASIS-to-greater-trochanter distance = 0.1288 · leg length − 48.56 (mm),
#: used when it was not measured.
DAVIS_1991_ASIS_TROCHANTER = (0.1288, -48.56)
#: Plug-in Gait's values of the Davis angles, rad (Vicon Plug-in Gait Reference Guide: θ = 0.5,
#: β = 0.314); with them :func:`hjc_davis` reproduces the hip centres Nexus stored in
#: btkdata/PiG/PiG_Motion3_FF.c3d (``LFEP``/``RFEP``) to < 0.01 mm (tests/test_kinematics.py).
PIG_DAVIS_THETA_RAD = 0.5
PIG_DAVIS_BETA_RAD = 0.314
#: Plug-in Gait's default marker diameter, mm (Vicon Plug-in Gait Reference Guide) — the
#: Davis offsets are to the skin, so half of it is added to the ASIS–trochanter distance.
PIG_MARKER_DIAMETER_MM = 14.0

#: Markers of each supported marker set: role -> candidate names (first present wins).
#: ``{s}`` is the side prefix (``L``/``R`` or ``L_``/``R_``).
MARKER_SETS: dict[str, dict[str, tuple[str, ...]]] = {
    "winter": {"hip": ("{s}HIP",), "knee": ("{s}KNE",), "ankle": ("{s}ANK",), "heel": ("{s}HEE",),
               "toe": ("{s}TOE",), "mt5": ("{s}MT5",), "trunk": ("{s}RIB",)},
    "leg2d": {"hip": ("{s}GTRO",), "knee": ("{s}LEK",), "ankle": ("{s}LM",), "heel": ("{s}HEE",),
              "toe": ("{s}MT5",), "trunk": ("{s}SHO",)},
    "pig": {"asis": ("{s}ASI",), "psis": ("{s}PSI",), "knee": ("{s}KNE",), "ankle": ("{s}ANK",),
            "heel": ("{s}HEE",), "toe": ("{s}TOE",), "sacrum": ("SACR", "VSAC"), "trunk": ("C7",),
            "thigh_wand": ("{s}THI",), "shank_wand": ("{s}TIB", "{s}SHA"),
            "knee_medial": ("{s}KNE_2",), "ankle_medial": ("{s}ANK_2",)},
    "isb": {"asis": ("{s}IAS",), "psis": ("{s}IPS",), "knee": ("{s}FLE", "{s}FME"), "ankle": ("{s}FAL", "{s}TAM"),
            "heel": ("{s}FCC",), "toe": ("{s}FM1", "{s}FM5"), "trunk": ("CV7",)},
}
#: Roles whose candidate markers are averaged (midpoints) rather than taken first-present.
_MIDPOINT_ROLES = {("isb", "knee"), ("isb", "ankle"), ("isb", "toe")}
_PREFIX = {"winter": {"left": "L", "right": "R"}, "leg2d": {"left": "L", "right": "R"},
           "pig": {"left": "L", "right": "R"}, "isb": {"left": "L_", "right": "R_"}}
#: Leg points every marker set provides (the hip comes from the hip marker or a pelvis regression).
_LEG_ROLES = ("knee", "ankle", "heel", "toe")
#: Neutral world angle φ0 of each model segment: θ = φ - φ0.
_PHI_NEUTRAL = {"thigh": np.pi / 2, "shank": np.pi / 2, "foot": 0.0, "hat": -np.pi / 2, "pelvis": 0.0}


# ----------------------------------------------------------------------------- small helpers


def segment_angle(proximal: np.ndarray, distal: np.ndarray) -> np.ndarray:
    """Absolute sagittal angle φ of the vector proximal -> distal (module docstring), rad.

    Parameters
    ----------
    proximal, distal
        (n, 2) ``(x, z)`` or (n, 3) ``(x, y, z)`` lab positions, m.

    Returns
    -------
    (n,) rad in (-π, π], ``atan2(-Δz, Δx)``: right-handed about +Y from +X.
    """
    d = np.asarray(distal, dtype=float) - np.asarray(proximal, dtype=float)
    dz = d[..., -1]
    return np.arctan2(-dz, d[..., 0])


def wrap(a: np.ndarray) -> np.ndarray:
    """Angles wrapped to (-π, π]."""
    return np.pi - np.mod(np.pi - np.asarray(a, dtype=float), 2.0 * np.pi)


def _rotate_about_y(theta: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate (n, 2) ``(x, z)`` vectors by ``-theta`` about +Y (express lab vectors in a segment frame)."""
    c, s = np.cos(theta), np.sin(theta)
    x, z = v[..., 0], v[..., 1]
    return np.stack([x * c - z * s, x * s + z * c], axis=-1)


def progression_rotation(pelvis: np.ndarray) -> np.ndarray:
    """Rotation about Z taking the mean horizontal pelvis displacement to +X (exact heading).

    Parameters
    ----------
    pelvis
        (n, 3) m, any pelvis / trunk point in a Z-up lab frame (NaN allowed).

    Returns
    -------
    (3, 3) ``R`` with ``x_sagittal = R @ x``; identity when the pelvis moves < 5 cm
    horizontally (treadmill, standing) or has < 2 valid samples.
    """
    p = np.asarray(pelvis, dtype=float)
    ok = np.all(np.isfinite(p), axis=1)
    if ok.sum() < 2:
        return np.eye(3)
    p = p[ok]
    d = p[-1, :2] - p[0, :2]
    if np.hypot(*d) < 0.05:
        return np.eye(3)
    a = np.arctan2(d[1], d[0])
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])


def apply_rotation(x: np.ndarray, R: np.ndarray) -> np.ndarray:
    """``x @ R.T`` for (n, 3) arrays (markers, forces, COP, moments), NaN preserved."""
    return np.asarray(x, dtype=float) @ np.asarray(R, dtype=float).T


def sagittal(points: np.ndarray, rotation: np.ndarray | None) -> np.ndarray:
    """(n, 3) lab points -> (n, 2) (x, z) m in the sagittal frame of the kinematics (after ``rotation``).

    Parameters
    ----------
    points
        (n, 3) m, lab frame.
    rotation
        (3, 3) lab -> progression frame (:func:`progression_rotation`), or None when the lab x is the progression.
    """
    p = np.asarray(points, dtype=float)
    return (p if rotation is None else p @ np.asarray(rotation).T)[:, [0, 2]]


# ----------------------------------------------------------------------------- hip joint centre


def pelvis_frame(lasis: np.ndarray, rasis: np.ndarray, mid_psis: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Pelvis frame from the ASIS and the mid-PSIS (or sacrum) markers, lab frame.

    Parameters
    ----------
    lasis, rasis, mid_psis
        (n, 3) m.

    Returns
    -------
    origin (n, 3) m (mid-ASIS), ex (anterior), ey (left), ez (up): (n, 3) unit vectors.
    """
    origin = 0.5 * (lasis + rasis)
    ey = lasis - rasis
    ey = ey / np.linalg.norm(ey, axis=1, keepdims=True)
    fwd = origin - mid_psis
    ex = fwd - np.sum(fwd * ey, axis=1, keepdims=True) * ey
    ex = ex / np.linalg.norm(ex, axis=1, keepdims=True)
    ez = np.cross(ex, ey)
    return origin, ex, ey, ez


def hjc_harrington(lasis: np.ndarray, rasis: np.ndarray, mid_psis: np.ndarray) -> dict[str, np.ndarray]:
    """Hip joint centres by Harrington et al. 2007 (:data:`HARRINGTON_2007`).

    Pelvic width PW and depth PD are the per-trial medians of the marker distances.

    Parameters
    ----------
    lasis, rasis, mid_psis
        (n, 3) lab positions, m.

    Returns
    -------
    ``{"left": (n, 3), "right": (n, 3)}`` lab positions, m.
    """
    origin, ex, ey, ez = pelvis_frame(lasis, rasis, mid_psis)
    pw = float(np.nanmedian(np.linalg.norm(lasis - rasis, axis=1))) * 1e3
    pd_ = float(np.nanmedian(np.linalg.norm(origin - mid_psis, axis=1))) * 1e3
    dims = {"PW": pw, "PD": pd_}
    off = {k: (c * dims[var] + b) * 1e-3 for k, (var, c, b) in HARRINGTON_2007.items()}
    out = {}
    for side, sgn in (("left", 1.0), ("right", -1.0)):
        out[side] = origin + off["anterior"] * ex + off["superior"] * ez + sgn * off["lateral"] * ey
    return out


def point_in_pelvis(lasis: np.ndarray, rasis: np.ndarray, mid_psis: np.ndarray, point: np.ndarray) -> np.ndarray:
    """A point in the pelvis frame of :func:`pelvis_frame` (the frame of the hip regressions).

    Parameters
    ----------
    lasis, rasis, mid_psis, point
        (n, 3) lab positions, m.

    Returns
    -------
    (n, 3) m: anterior, left, up from the mid-ASIS (a regression's hip centre is constant in it; a lab's
    virtual hip centre is too when the lab placed it by a pelvis-fixed rule).
    """
    origin, ex, ey, ez = pelvis_frame(lasis, rasis, mid_psis)
    d = np.asarray(point, dtype=float) - origin
    return np.column_stack([np.sum(d * ex, axis=1), np.sum(d * ey, axis=1), np.sum(d * ez, axis=1)])


def chord_geometry(proximal: np.ndarray, lateral: np.ndarray, centre: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """How a joint centre sits relative to its lateral marker: what :func:`chord_joint_centre` fixes.

    The chord function puts the centre ``J`` at ``|J - C| = offset`` from the lateral marker ``C`` with the
    angle ``A - J - C`` (``A`` the proximal joint centre) a right angle; a centre placed otherwise (a static
    trial's point carried by a segment frame, a medial-marker midpoint) shows another distance or angle.

    Parameters
    ----------
    proximal, lateral, centre
        (n, 3) lab positions, m (``A``, ``C``, ``J``).

    Returns
    -------
    ``(|J - C|, angle A-J-C)``: (n,) m and (n,) rad (π / 2 on the chord).
    """
    a, c, j = (np.asarray(x, dtype=float) for x in (proximal, lateral, centre))
    ja, jc = a - j, c - j
    dist = np.linalg.norm(jc, axis=1)
    cos_ = np.sum(ja * jc, axis=1) / (np.linalg.norm(ja, axis=1) * dist)
    return dist, np.arccos(np.clip(cos_, -1.0, 1.0))


def hjc_functional(pelvis_rot: np.ndarray, pelvis_origin: np.ndarray, thigh_rot: np.ndarray,
                   thigh_origin: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Functional hip joint centre by the symmetrical centre of rotation estimation (SCoRE; Ehrig, Taylor, Duda &
    Heller 2006, J. Biomech. 39:2798-2809): the point fixed in both the pelvis and the thigh frames, by linear least
    squares over the frames.

    Parameters
    ----------
    pelvis_rot, thigh_rot
        (n, 3, 3) rotations of the pelvis and thigh (technical) frames, columns the frame axes in the lab.
    pelvis_origin, thigh_origin
        (n, 3) their origins, m.

    Returns
    -------
    ``(c_pelvis, c_thigh, singular_values)``: the centre in the pelvis frame (3,) m and in the thigh frame (3,) m,
    and the (6,) singular values of the system (a small last one: a motion close to one axis, the centre poorly
    placed along it).  Frames with a NaN are left out.  The one SCoRE implementation is
    :func:`gaitlab.calibration.score_centre` (ball joint: no hinge); this names its inputs for the hip.

    Raises
    ------
    InputError
        Fewer than :data:`gaitlab.calibration.MIN_FUNCTIONAL_FRAMES` frames with both frames defined.
    """
    try:
        return score_centre(pelvis_rot, pelvis_origin, thigh_rot, thigh_origin, hinge=False)
    except ValueError as exc:
        raise InputError(None, str(exc), field="markers") from None


def hjc_davis(lasis: np.ndarray, rasis: np.ndarray, mid_psis: np.ndarray, leg_length: Mapping[str, float], *,
              asis_trochanter: Mapping[str, float] | None = None, inter_asis: float | None = None,
              marker_diameter: float = PIG_MARKER_DIAMETER_MM * 1e-3,
              theta: float = DAVIS_1991_THETA_RAD, beta: float = DAVIS_1991_BETA_RAD) -> dict[str, np.ndarray]:
    """Hip joint centres by Davis et al. 1991 (the Plug-in Gait regression).

    Parameters
    ----------
    lasis, rasis, mid_psis
        (n, 3) lab positions, m.
    leg_length
        ``{"left": m, "right": m}`` (ASIS to medial malleolus).
    asis_trochanter
        ``{"left": m, "right": m}``; default :data:`DAVIS_1991_ASIS_TROCHANTER` of leg length.
    inter_asis
        m; default the median LASI–RASI distance.
    marker_diameter
        m (half of it is added to the ASIS–trochanter distance).
    theta, beta
        rad, the regression angles (Plug-in Gait uses 0.5 and 0.314 rad).

    Returns
    -------
    ``{"left": (n, 3), "right": (n, 3)}`` lab positions, m.
    """
    origin, ex, ey, ez = pelvis_frame(lasis, rasis, mid_psis)
    aa = 0.5 * (inter_asis if inter_asis is not None
                else float(np.nanmedian(np.linalg.norm(lasis - rasis, axis=1))))
    out = {}
    for side, sgn in (("left", 1.0), ("right", -1.0)):
        ll_mm = leg_length[side] * 1e3
        c = (DAVIS_1991_C[0] * ll_mm + DAVIS_1991_C[1]) * 1e-3
        at = (asis_trochanter[side] if asis_trochanter is not None
              else (DAVIS_1991_ASIS_TROCHANTER[0] * ll_mm + DAVIS_1991_ASIS_TROCHANTER[1]) * 1e-3)
        r = at + 0.5 * marker_diameter
        x = c * np.cos(theta) * np.sin(beta) - r * np.cos(beta)
        y = -(c * np.sin(theta) - aa)
        z = -c * np.cos(theta) * np.cos(beta) - r * np.sin(beta)
        out[side] = origin + x * ex + sgn * y * ey + z * ez
    return out


def chord_joint_centre(proximal: np.ndarray, wand: np.ndarray, lateral: np.ndarray, offset: float,
                       rotation: float = 0.0) -> np.ndarray:
    """Plug-in Gait "chord function": a joint centre from the lateral marker and the joint width.

    The centre ``J`` lies on the circle of points at ``|J - C| = offset`` (half the joint width plus
    the marker radius) with ``(A - J) ⟂ (C - J)``, where ``A`` is the proximal joint centre and ``C``
    the lateral joint marker.  With ``rotation = 0`` it lies in the plane of ``A``, ``C`` and the
    segment's wand marker ``B``, on the side of the line ``A–C`` away from the wand (medial).  With a
    rotation offset ``β`` (Plug-in Gait's thigh / shank rotation from the static KAD calibration) it
    is the point of that circle where the wand, seen along the segment axis ``A - J``, is rotated by
    ``β`` from the lateral marker: ``β_J = ∠(proj(B - J), proj(C - J))`` about ``A - J``, positive
    counter-clockwise (the convention of pyCGM2's ``chord``, solved here by fixed-point iteration).
    Knee: A = hip centre, B = THI, C = KNE; ankle: A = knee centre, B = TIB, C = ANK (Vicon Plug-in
    Gait Reference Guide, "chord function"; Davis et al. 1991).

    Parameters
    ----------
    proximal, wand, lateral
        (n, 3) lab positions, m.
    offset
        m.
    rotation
        β, rad (see :func:`pig_wand_rotation` for the sign per side).

    Returns
    -------
    (n, 3) lab positions, m.
    """
    a = np.asarray(proximal, dtype=float)
    c = np.asarray(lateral, dtype=float)
    b = np.asarray(wand, dtype=float)
    ac = a - c
    length = np.linalg.norm(ac, axis=1, keepdims=True)
    u = ac / length
    bc = b - c
    w = bc - np.sum(bc * u, axis=1, keepdims=True) * u
    w = -w / np.linalg.norm(w, axis=1, keepdims=True)
    cos_a = np.clip(offset / length, -1.0, 1.0)
    sin_a = np.sqrt(1.0 - cos_a ** 2)
    if rotation == 0.0:
        return c + offset * (cos_a * u + sin_a * w)
    v = np.cross(u, w)
    alpha = np.full(a.shape[0], float(rotation))
    for _ in range(CHORD_ITERATIONS):  # β_J(α) = α + O(offset / |A - C|): converges in a few steps
        j = c + offset * (cos_a * u + sin_a * (np.cos(alpha)[:, None] * w + np.sin(alpha)[:, None] * v))
        step = rotation - _wand_angle(a, b, c, j)
        alpha = alpha + step
        if np.all(~np.isfinite(step) | (np.abs(step) < 1e-12)):
            break
    return c + offset * (cos_a * u + sin_a * (np.cos(alpha)[:, None] * w + np.sin(alpha)[:, None] * v))


#: Fixed-point iterations of the rotated chord function (measured: < 1e-11 rad after 30 on the corpus).
CHORD_ITERATIONS = 30


def _wand_angle(a: np.ndarray, b: np.ndarray, c: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Signed angle (rad) from proj(B - J) to proj(C - J) about the segment axis A - J, (n,)."""
    n = a - j
    n = n / np.linalg.norm(n, axis=1, keepdims=True)
    pb = (b - j) - np.sum((b - j) * n, axis=1, keepdims=True) * n
    pc = (c - j) - np.sum((c - j) * n, axis=1, keepdims=True) * n
    sin_ = np.sum(np.cross(pb, pc) * n, axis=1)
    cos_ = np.sum(pb * pc, axis=1)
    return np.arctan2(sin_, cos_)


#: Sign of Plug-in Gait's ``{S}ThighRotation`` / ``{S}ShankRotation`` (PROCESSING, rad) as the chord rotation
#: β of :func:`chord_joint_centre`, per side.  Measured, not assumed: on corpus/moissenet__walkNorm_NP1002a12 and
#: corpus/biomechzoo__HC036A10 the lab's LFEO / RFEO / LTIO / RTIO are reproduced to ~2 mm with β = -offset on
#: the left and +offset on the right, and miss by 12-70 mm with the opposite signs.
PIG_WAND_ROTATION_SIGN = {"left": -1.0, "right": 1.0}


def pig_wand_rotation(offset: float, side: str) -> float:
    """The chord rotation β (rad) of a Plug-in Gait thigh / shank rotation offset (rad) on ``side``."""
    return PIG_WAND_ROTATION_SIGN[side] * float(offset)


#: An ``{S}AnkleAbAdd`` below this (rad) is zero: Nexus Plug-in Gait writes 0 as ~1e-17 (the corpus' PiG trials).
ANKLE_ABADD_ZERO_RAD = 1e-9
#: Sign of Plug-in Gait / CGM 2.x's ``{S}AnkleAbAdd`` (PROCESSING, rad) as the rotation of the chord's ankle centre
#: about the lateral malleolus marker, axis ``(KJC - ANK) × (AJC - ANK)`` (in the frontal plane of the shank),
#: per side (:func:`rotate_about`).  Measured, not assumed: on corpus/pyc3dserver__pyCGM2_lower_limb_CGM24_Walking01
#: (AnkleAbAdd +8.9° / -13.2° L / R) the file's LTIO / RTIO are reproduced to 0.05 / 0.04 mm (median) with -offset
#: on the left and +offset on the right (the chord alone: 6.7 / 9.7 mm sagittal).  Verified on that one writer only
#: (pyCGM2, CGM 2.4): every Nexus Plug-in Gait trial of the corpus stores 0, so the sign for Nexus is unverified,
#: and :func:`plug_in_gait_options` says so in the notes (results.json) whenever it applies a non-zero value.
ANKLE_ABADD_SIGN = {"left": -1.0, "right": 1.0}
#: Largest ankle ab / adduction rotation :func:`sagittal_kinematics` accepts (rad): a quarter turn; more is a value
#: in degrees or a units error (the corpus' only non-zero values: 8.9° / 13.2°).
ANKLE_ABADD_MAX_RAD = np.pi / 2


def rotate_about(points: np.ndarray, centre: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotate ``points`` about the line through ``centre`` along ``axis`` by ``angle`` (rad, right-handed; Rodrigues).

    Parameters
    ----------
    points, centre, axis
        (n, 3) m (``axis`` any length).
    angle
        rad.

    Returns
    -------
    (n, 3) m.
    """
    k = np.asarray(axis, dtype=float)
    k = k / np.linalg.norm(k, axis=1, keepdims=True)
    v = np.asarray(points, dtype=float) - centre
    c, s = np.cos(angle), np.sin(angle)
    return centre + v * c + np.cross(k, v) * s + k * np.sum(k * v, axis=1, keepdims=True) * (1.0 - c)


# ----------------------------------------------------------------------------- the result


@dataclass(frozen=True)
class SagittalKinematics:
    """Sagittal kinematics of one trial (lab frame after :attr:`rotation`; SI).

    Attributes
    ----------
    time : (n,) s.
    marker_set : 'winter' / 'leg2d' / 'pig' / 'isb' / 'opensim'.
    legs : legs present, subset of ("left", "right").
    base : (n, 3) ``[x m, z m, pitch rad]``: the pelvis point (mean hip joint centre) and the
        rotation of the HAT / pelvis frame about +Y (forward lean +).
    segment_angles : ``"hat"``, ``"pelvis"``, ``"l_thigh"``, ``"l_shank"``, ``"l_foot"``, ... ->
        (n,) rad, absolute φ (module docstring), unwrapped in time.
    joint_angles : ``"l_hip"``, ``"l_knee"``, ``"l_ankle"``, ... -> (n,) rad (hip flexion,
        knee flexion, ankle dorsiflexion +).
    joint_centres : ``"pelvis"``, ``"l_hip"``, ``"l_knee"``, ``"l_ankle"``, ... -> (n, 2) ``(x, z)`` m.
    foot_points : ``"l_heel"``, ``"l_toe"`` -> (n, 2) ``(x, z)`` m.
    foot_markers : side -> (n, k, 3) m: 3-D ankle, heel, toe points (for assigning
        force-plate contacts by COP distance; same frame as everything else).
    segment_lengths : ``"l_thigh"``, ``"l_shank"``, ``"l_foot"`` (heel–toe), ``"hat"`` -> m, the
        per-trial medians.
    foot_offset : side -> rad, subtracted from the ankle angle.
    rotation : (3, 3) applied to the input markers (``x_here = R @ x_input``); rotate force
        plates by it too (:func:`apply_rotation`).
    pitch_from : 'trunk' / 'pelvis'.
    notes : what was assumed.
    joint_centres_3d : ``"l_hip"``, ``"l_knee"``, ``"l_ankle"``, ... -> (n, 3) m, the measured joint centres
        in 3-D (same frame as everything else; ``joint_centres`` holds their (x, z)).
    """

    time: np.ndarray
    marker_set: str
    legs: tuple[str, ...]
    base: np.ndarray
    segment_angles: dict[str, np.ndarray]
    joint_angles: dict[str, np.ndarray]
    joint_centres: dict[str, np.ndarray]
    foot_points: dict[str, np.ndarray]
    foot_markers: dict[str, np.ndarray]
    segment_lengths: dict[str, float]
    foot_offset: dict[str, float]
    rotation: np.ndarray
    pitch_from: str
    notes: tuple[str, ...] = field(default_factory=tuple)
    joint_centres_3d: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def n_frames(self) -> int:
        return int(self.time.shape[0])

    def model_lengths(self, hat_length: float | None = None) -> dict[str, float]:
        """Segment lengths for :func:`gaitlab.model.anthropometry.segment_parameters`, m.

        Thigh / shank / foot: mean of the legs present; ``hat``: measured (hip to the trunk
        marker) or ``hat_length`` (required when the trial has no trunk marker).
        """
        out = {}
        for seg in ("thigh", "shank", "foot"):
            out[seg] = float(np.mean([self.segment_lengths[f"{s[0]}_{seg}"] for s in self.legs]))
        if hat_length is not None:
            out["hat"] = float(hat_length)
        elif "hat" in self.segment_lengths:
            out["hat"] = self.segment_lengths["hat"]
        return out

    def foot_com(self, fraction: float = 0.5, side: str | None = None) -> tuple[float, float]:
        """Foot centre of mass in the model's foot frame (origin ankle, X forward at neutral), m.

        The COM is put at ``fraction`` of the heel -> toe marker line (Winter / leg2d: 0.5 of
        heel–MT5) and expressed in the foot frame (median over frames; mean of the legs).
        """
        vals = []
        for s in (self.legs if side is None else (side,)):
            k = s[0]
            heel, toe = self.foot_points[f"{k}_heel"], self.foot_points[f"{k}_toe"]
            com = heel + fraction * (toe - heel)
            th = self.segment_angles[f"{k}_foot"]
            local = _rotate_about_y(th, com - self.joint_centres[f"{k}_ankle"])
            vals.append(np.nanmedian(local, axis=0))
        v = np.mean(vals, axis=0)
        return float(v[0]), float(v[1])

    def model_angles(self) -> dict[str, np.ndarray]:
        """θ (rad, rotation about +Y from the neutral pose) of every segment, incl. ``"pitch"``."""
        out = {"pitch": self.base[:, 2]}
        for s in self.legs:
            for seg in ("thigh", "shank", "foot"):
                key = f"{s[0]}_{seg}"
                out[key] = self.segment_angles[key] - _PHI_NEUTRAL[seg]
        return out

    def translations(self, lengths: Mapping[str, Mapping[str, float]] | Mapping[str, float],
                     hip: bool = False) -> dict[str, np.ndarray]:
        """Joint-centre translations for the model's sliding knee / ankle joints, m.

        The model places the knee at ``pelvis + R(θ_thigh) (0, -L_thigh)`` and the ankle at
        ``knee + R(θ_shank) (0, -L_shank)``; the measured centres differ (per-side lengths,
        skin motion, the two hips projected onto one pelvis point).  These translations, along
        the parent segment's X and Z axes, make the model's knee and ankle coincide with the
        measured ones.

        Parameters
        ----------
        lengths
            Nominal model lengths: ``{"thigh": m, "shank": m}`` or per side
            ``{"left": {"thigh": m, "shank": m}, ...}``.

        hip
            Also the sliding hips' translations (each side's hip centre from the pelvis point in the HAT /
            pelvis frame, ``{s}_hip_tx`` / ``_tz``); the knee is then placed from the side's hip.

        Returns
        -------
        ``{"l_knee_tx", "l_knee_tz", "l_ankle_tx", "l_ankle_tz", ...}`` -> (n,) m.
        """
        th = self.model_angles()
        out = {}
        pelvis = self.joint_centres["pelvis"]
        for side in self.legs:
            s = side[0]
            lens: Any = lengths[side] if side in lengths else lengths
            if hip:
                local = _rotate_about_y(th["pitch"], self.joint_centres[f"{s}_hip"] - pelvis)
                out[f"{s}_hip_tx"], out[f"{s}_hip_tz"] = local[:, 0], local[:, 1]
            knee_origin = self.joint_centres[f"{s}_hip"] if hip else pelvis
            for joint, parent, origin in (("knee", "thigh", knee_origin), ("ankle", "shank", None)):
                org = origin if origin is not None else self.joint_centres[f"{s}_knee"]
                local = _rotate_about_y(th[f"{s}_{parent}"], self.joint_centres[f"{s}_{joint}"] - org)
                out[f"{s}_{joint}_tx"] = local[:, 0]
                out[f"{s}_{joint}_tz"] = local[:, 1] + float(lens[parent])
        return out

    def to_q(self, model: Any) -> np.ndarray:
        """Coordinates ``q`` (n, nq) for a :class:`gaitlab.model.sagittal.SagittalModel`.

        The order is the model's ``coordinate_names``; joint angles in gaitlab conventions;
        sliding translations (if the model has sliding joints) from :meth:`translations`
        with the model's segment lengths.
        """
        angles = dict(self.joint_angles)
        missing = [s for s in model.legs if s not in self.legs]
        if missing:
            raise InputError(None, f"model has legs {model.legs} but the kinematics only {self.legs}", field="legs")
        trans = None
        if model.sliding:
            lens = {side: {seg: model.params.segment(side, seg).length for seg in ("thigh", "shank")}
                    for side in model.legs}
            trans = self.translations(lens, hip="hip" in model.sliding)
        return model.pack(self.base, angles, trans)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (lengths, offsets, notes) — no time series."""
        return {"marker_set": self.marker_set, "legs": list(self.legs), "frames": self.n_frames,
                "segment_lengths_m": self.segment_lengths, "foot_offset_rad": self.foot_offset,
                "pitch_from": self.pitch_from, "rotation": np.asarray(self.rotation).tolist(),
                "notes": list(self.notes)}


# ----------------------------------------------------------------------------- marker sets


def _side_names(marker_set: str, side: str, role: str) -> list[str]:
    pre = _PREFIX[marker_set][side]
    return [n.format(s=pre) for n in MARKER_SETS[marker_set].get(role, ())]


def _lookup(markers: Mapping[str, np.ndarray]) -> dict[str, str]:
    return {k.upper(): k for k in markers}


def _get(markers: Mapping[str, np.ndarray], lut: dict[str, str], marker_set: str, side: str, role: str,
         path: Any = None, required: bool = True) -> np.ndarray | None:
    names = _side_names(marker_set, side, role)
    present = [lut[n.upper()] for n in names if n.upper() in lut]
    if (marker_set, role) in _MIDPOINT_ROLES:
        if len(present) == len(names):
            return np.mean([np.asarray(markers[p], dtype=float) for p in present], axis=0)
        present = present[:1] if present else []
    if present:
        return np.asarray(markers[present[0]], dtype=float)
    if required:
        raise InputError(path, f"marker set '{marker_set}' needs {' + '.join(names)} for the {side} {role}; "
                         f"available: {sorted(markers)[:40]}", field="markers")
    return None


def _need(markers: Mapping[str, np.ndarray], lut: dict[str, str], marker_set: str, side: str, role: str,
          path: Any = None) -> np.ndarray:
    """:func:`_get` of a required role (raises when absent)."""
    v = _get(markers, lut, marker_set, side, role, path)
    if v is None:  # pragma: no cover - _get raises first
        raise InputError(path, f"no {side} {role} marker", field="markers")
    return v


def detect_marker_set(names: list[str] | tuple[str, ...] | Mapping[str, Any]) -> str:
    """The marker set of a trial from its marker names: 'pig', 'isb', 'winter', 'leg2d', else a set of
    :mod:`gaitlab.markersets` (the marker map in effect, when one is, wins over every set).

    Raises
    ------
    InputError
        When no known set is complete for at least one leg (the message lists the roles still missing and
        the file's labels).
    """
    if markersets.active_map() is not None:
        return markersets.detect(list(names)).name
    up = {n.upper() for n in names}
    for ms in ("pig", "isb", "leg2d", "winter"):
        for side in SIDES:
            optional = ("trunk", "mt5", "sacrum", "psis", "thigh_wand", "shank_wand", "knee_medial", "ankle_medial")
            roles = [r for r in MARKER_SETS[ms] if r not in optional]
            if all(any(n.upper() in up for n in _side_names(ms, side, r)) for r in roles):
                if ms == "pig" and not (any(n.upper() in up for n in _side_names(ms, side, "psis"))
                                        or "SACR" in up or "VSAC" in up):
                    continue
                if ms == "isb" and not any(n.upper() in up for n in _side_names(ms, side, "psis")):
                    continue
                return ms
    return markersets.detect(list(names)).name


def _legs_present(markers: Mapping[str, np.ndarray], marker_set: str) -> tuple[str, ...]:
    lut = _lookup(markers)
    legs = []
    for side in SIDES:
        roles = ["knee", "ankle", "heel", "toe"] + (["hip"] if marker_set in ("winter", "leg2d") else [])
        def ok(r: str, side: str = side) -> bool:
            hits = [n.upper() in lut for n in _side_names(marker_set, side, r)]
            return all(hits) if (marker_set, r) in _MIDPOINT_ROLES else any(hits)

        if all(ok(r) for r in roles):
            legs.append(side)
    return tuple(legs)


def legs_with_markers(markers: Mapping[str, np.ndarray], marker_set: str) -> tuple[str, ...]:
    """Legs whose markers of ``marker_set`` are all present by name (subset of ("left", "right"))."""
    return _legs_present(markers, marker_set)


def used_markers(markers: Mapping[str, Any], marker_set: str = "auto", *, chord: bool = False) -> list[str]:
    """Names of the markers :func:`sagittal_kinematics` reads for this trial (as spelled in ``markers``).

    ``chord``: include the Plug-in Gait thigh / shank wands (needed with ``joint_widths``).
    Optional markers (trunk, medial knee / ankle, sacrum) are included when present.
    """
    ms = detect_marker_set(list(markers)) if marker_set == "auto" else marker_set
    lut = _lookup(markers)
    roles = [r for r in MARKER_SETS[ms] if chord or r not in ("thigh_wand", "shank_wand")]
    out: list[str] = []
    for side in SIDES:
        for role in roles:
            for n in _side_names(ms, side, role):
                if n.upper() in lut and lut[n.upper()] not in out:
                    out.append(lut[n.upper()])
    return out


def valid_window(markers: Mapping[str, np.ndarray], names: list[str] | tuple[str, ...], max_gap: int = 0
                 ) -> tuple[int, int]:
    """Longest frame range ``[start, stop)`` in which every marker in ``names`` is present.

    Gaps of at most ``max_gap`` frames inside the range are tolerated (fill them afterwards,
    e.g. :func:`gaitlab.signal.fill_gaps`).  Markers leaving the capture volume at the start or
    the end of a trial (PlugInC3D.c3d) are the usual reason to crop.

    Raises
    ------
    InputError
        When no frame has all the markers.
    """
    if not names:
        raise InputError(None, "no marker names given", field="markers")
    ok = np.all([np.all(np.isfinite(np.asarray(markers[n], dtype=float)), axis=1) for n in names], axis=0)
    for a, b in find_gaps(ok):
        if 0 < a and b < ok.size and b - a <= max_gap:
            ok[a:b] = True
    runs = [(a, b) for a, b in find_gaps(~ok)]
    if not runs:
        raise InputError(None, f"no frame where all of {list(names)} are present", field="markers")
    a, b = max(runs, key=lambda r: r[1] - r[0])
    return int(a), int(b)


def sagittal_kinematics(markers: Mapping[str, np.ndarray], rate: float, *, marker_set: str = "auto",
                        legs: tuple[str, ...] | None = None, hjc: str = "harrington",
                        hjc_params: Mapping[str, Any] | None = None, pitch_from: str = "auto",
                        foot_offset: Mapping[str, float] | float = 0.0, progression: str | np.ndarray = "auto",
                        joint_widths: Mapping[str, Mapping[str, float]] | None = None,
                        wand_rotations: Mapping[str, Mapping[str, float]] | None = None,
                        ankle_abadd: Mapping[str, float] | None = None,
                        marker_diameter: float = PIG_MARKER_DIAMETER_MM * 1e-3,
                        path: Any = None) -> SagittalKinematics:
    """Sagittal kinematics from marker trajectories.

    Parameters
    ----------
    markers
        name -> (n, 3) m, lab frame with Z up (e.g. :attr:`gaitlab.trial.Trial.markers`).
        Filter them beforehand if wanted (:func:`gaitlab.signal.butter_lowpass`); gaps (NaN)
        propagate to the outputs.
    rate
        Hz.
    marker_set
        'auto' (:func:`detect_marker_set`), 'winter', 'leg2d', 'pig' or 'isb'.
    legs
        Legs to compute (default: every leg whose markers are present).
    hjc
        Hip joint centre for 'pig' / 'isb': 'harrington' (default) or 'davis' (needs
        ``hjc_params={"leg_length": {"left": m, "right": m}}``, optionally ``asis_trochanter``
        (per side), ``inter_asis``, ``marker_diameter`` in m and ``theta``, ``beta`` in rad —
        :data:`PIG_DAVIS_THETA_RAD` / :data:`PIG_DAVIS_BETA_RAD` to match Plug-in Gait).
    pitch_from
        'auto' (trunk marker if present, else pelvis), 'trunk' or 'pelvis'.
    foot_offset
        rad, subtracted from the ankle angle (per side mapping or one value).
    progression
        'auto' (heading of the pelvis motion, :func:`progression_rotation`), 'none', or a (3, 3)
        rotation to apply.
    joint_widths
        'pig' only: ``{"knee": {"left": m, "right": m}, "ankle": {...}}`` (Plug-in Gait
        ``KneeWidth`` / ``AnkleWidth``).  When given, knee and ankle centres come from
        :func:`chord_joint_centre` with the THI / TIB wands and offset ``width / 2 +
        marker_diameter / 2``, as Plug-in Gait computes them; otherwise the KNE / ANK markers.
    wand_rotations
        With ``joint_widths``: ``{"knee": {side: rad}, "ankle": {side: rad}}``, the chord rotation β of
        each joint (:func:`pig_wand_rotation` of Plug-in Gait's thigh / shank rotation offsets); 0 when
        absent.
    ankle_abadd
        With ``joint_widths``: ``{side: rad}``, the rotation of the chord's ankle centre about the ANK marker in the
        shank's frontal plane (:data:`ANKLE_ABADD_SIGN` times Plug-in Gait / CGM 2.x ``{S}AnkleAbAdd``); none when
        absent.
    marker_diameter
        m, for the chord offsets.
    path
        Source file, for error messages.

    Returns
    -------
    SagittalKinematics
    """
    markers, ms, notes = _usable_markers(markers, rate, marker_set, path)
    ankle_abadd = _checked_ankle_abadd(ankle_abadd, joint_widths, path)
    named = None if ms in MARKER_SETS else ms
    if named is not None:
        markers, ms, hjc, hjc_params = _named_set(markers, named, hjc, hjc_params, path, notes)
    n = next(iter(markers.values())).shape[0]
    lut = _lookup(markers)
    present = _legs_present(markers, ms)
    legs_requested = legs is not None
    legs = tuple(s for s in SIDES if s in (legs if legs is not None else present))
    if not legs or any(s not in present for s in legs):
        raise InputError(path, f"legs {legs or '()'} requested but marker set '{ms}' is complete for {present}",
                         field="legs")
    pelvis_markers = _pelvis_markers(markers, lut, ms, path, notes)
    progression_point = (0.5 * (pelvis_markers[0] + pelvis_markers[1]) if pelvis_markers is not None
                         else _need(markers, lut, ms, legs[0], "hip", path))
    R = _progression(progression, progression_point, path)
    rot = {k: apply_rotation(v, R) for k, v in markers.items()}
    raw = _hip_centres(rot, ms, legs, pelvis_markers, R, hjc, hjc_params, marker_diameter, path, notes)
    rl = _lookup(rot)
    for side in legs:
        for role in ("knee", "ankle", "heel", "toe"):
            raw[f"{side[0]}_{role}"] = _need(rot, rl, ms, side, role, path)
    _knee_ankle_centres(raw, rot, rl, ms, legs, joint_widths, wand_rotations, marker_diameter, path, notes,
                        ankle_abadd)
    legs = _legs_seen(raw, rl, ms, legs, legs_requested, path, notes)
    trunk = None
    for side in (legs + tuple(x for x in SIDES if x not in legs)):
        trunk = _get(rot, rl, ms, side, "trunk", path, required=False)
        if trunk is not None:
            break
    kin = _assemble(raw, trunk, pelvis_markers is not None, legs, ms, n, rate, pitch_from, foot_offset, R, path,
                    notes)
    return kin if named is None else replace(kin, marker_set=named)


def _checked_ankle_abadd(ankle_abadd: Mapping[str, Any] | None, joint_widths: Any, path: Any
                         ) -> dict[str, float] | None:
    """``sagittal_kinematics(ankle_abadd=)`` as ``{side: rad}``: sides of :data:`SIDES`, finite numbers within
    ±:data:`ANKLE_ABADD_MAX_RAD`, and only with ``joint_widths`` (it turns the chord's ankle centre; without the
    chord it would be ignored)."""
    if not ankle_abadd:
        return None
    if not isinstance(ankle_abadd, Mapping):
        raise InputError(path, f"ankle_abadd {ankle_abadd!r}; expected {{side: rad}}", field="ankle_abadd")
    if joint_widths is None:
        raise InputError(path, "ankle_abadd given without joint_widths; expected joint_widths too (it rotates the "
                         "chord's ankle centre, which needs the knee / ankle widths)", field="ankle_abadd")
    out: dict[str, float] = {}
    for side, v in ankle_abadd.items():
        if side not in SIDES:
            raise InputError(path, f"ankle_abadd side {side!r}; expected one of {SIDES}", field="ankle_abadd")
        try:
            out[side] = float(v)
        except (TypeError, ValueError):
            raise InputError(path, f"ankle_abadd {side} {v!r}; expected a number (rad)", field="ankle_abadd") from None
        if not (np.isfinite(out[side]) and abs(out[side]) <= ANKLE_ABADD_MAX_RAD):
            raise InputError(path, f"ankle_abadd {side} {out[side]:g} rad; expected |v| <= {ANKLE_ABADD_MAX_RAD:.4f} "
                             "rad (pi / 2; a value in degrees?)", field="ankle_abadd")
    return out


def _named_set(markers: Mapping[str, np.ndarray], name: str, hjc: str, hjc_params: Mapping[str, Any] | None,
               path: Any, notes: list[str]) -> tuple[dict[str, np.ndarray], str, str, Mapping[str, Any] | None]:
    """A set of :mod:`gaitlab.markersets`: its roles as the Plug-in Gait labels this route reads (no wands, so
    knee / ankle centres are the markers or the lateral / medial midpoints), the detection noted, and its hip
    regression unless the caller chose one."""
    canon, det = markersets.canonical_markers(markers, name, path)
    notes.append(det.note())
    notes += [f"marker-set alternative: {c}" for c in det.choices]
    if det.set.hip_regression == "davis" and hjc == "harrington":
        hjc, hjc_params = "davis", {"leg_length": dict(det.set.leg_length or {})}
    if hjc == "harrington" and all(f"{side} hip" in det.used for side in det.legs):
        hjc = "set"  # every leg has the set's (the lab's) own hip centre
    return canon, "pig", hjc, hjc_params


def _usable_markers(markers: Mapping[str, np.ndarray], rate: float, marker_set: str, path: Any
                    ) -> tuple[Mapping[str, np.ndarray], str, list[str]]:
    """Check the inputs of :func:`sagittal_kinematics`; drop never-seen markers; the marker set; notes."""
    if rate <= 0 or not np.isfinite(rate):
        raise InputError(path, f"rate {rate!r}; expected > 0 Hz", field="rate")
    if not markers:
        raise InputError(path, "no markers; expected marker trajectories", field="markers")
    ms = detect_marker_set(list(markers)) if marker_set == "auto" else marker_set
    if ms not in MARKER_SETS and not markersets.known(ms):
        raise InputError(path, f"marker set {ms!r}; expected one of {sorted(MARKER_SETS)}, {sorted(markersets.SETS)} "
                         "or 'auto'",
                         field="marker_set")
    for k, v in markers.items():
        a = np.asarray(v)
        if a.ndim != 2 or a.shape[1] != 3:
            raise InputError(path, f"marker {k} has shape {a.shape}; expected (n, 3) m", field=k)
    notes: list[str] = []
    empty = [k for k, v in markers.items() if not np.isfinite(np.asarray(v, dtype=float)).all(axis=1).any()]
    if empty:  # a marker never seen is absent (e.g. medial *_2 markers labelled but not captured)
        markers = {k: v for k, v in markers.items() if k not in empty}
        notes.append(f"markers without a single valid frame ignored: {', '.join(empty)}")
        if not markers:
            raise InputError(path, f"no marker has a valid frame ({', '.join(empty[:20])}); expected trajectories",
                             field="markers")
        if marker_set == "auto":
            try:
                ms = detect_marker_set(list(markers))
            except InputError:
                raise InputError(path, f"no marker set is complete once the markers without a valid frame "
                                 f"({', '.join(empty[:20])}) are left out; expected every marker of one leg "
                                 "captured", field="markers") from None
    return markers, ms, notes


def _pelvis_markers(markers: Mapping[str, np.ndarray], lut: dict[str, str], ms: str, path: Any, notes: list[str]
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """(LASIS, RASIS, mid-PSIS) (n, 3) m of the 'pig' / 'isb' sets (None for the others)."""
    if ms not in ("pig", "isb"):
        return None
    la = _need(markers, lut, ms, "left", "asis", path)
    ra = _need(markers, lut, ms, "right", "asis", path)
    lp = _get(markers, lut, ms, "left", "psis", path, required=False)
    rp = _get(markers, lut, ms, "right", "psis", path, required=False)
    if lp is not None and rp is not None:
        return la, ra, 0.5 * (lp + rp)
    sacr = _get(markers, lut, "pig", "left", "sacrum", path, required=False)
    if sacr is None:
        raise InputError(path, "need LPSI + RPSI (or SACR / VSAC) for the pelvis; expected posterior "
                         "pelvis markers", field="markers")
    notes.append("mid-PSIS taken from the sacral marker")
    return la, ra, sacr


def _progression(progression: str | np.ndarray, point: np.ndarray, path: Any) -> np.ndarray:
    """The (3, 3) rotation applied to the markers ('auto': the heading of ``point`` (n, 3) m)."""
    if isinstance(progression, str):
        if progression not in ("auto", "none"):
            raise InputError(path, f"progression {progression!r}; expected 'auto', 'none' or a 3x3 rotation",
                             field="progression")
        return progression_rotation(point) if progression == "auto" else np.eye(3)
    R = np.asarray(progression, dtype=float)
    if R.shape != (3, 3) or not np.allclose(R @ R.T, np.eye(3), atol=1e-9):
        raise InputError(path, "progression is not a 3x3 rotation matrix", field="progression")
    return R


def _hip_centres(rot: Mapping[str, np.ndarray], ms: str, legs: tuple[str, ...],
                 pelvis_markers: tuple[np.ndarray, np.ndarray, np.ndarray] | None, R: np.ndarray, hjc: str,
                 hjc_params: Mapping[str, Any] | None, marker_diameter: float, path: Any, notes: list[str]
                 ) -> dict[str, np.ndarray]:
    """``{s}_hip`` (and the pelvis line ends ``pelvis_ant`` / ``pelvis_post``) (n, 3) m, rotated frame."""
    raw: dict[str, np.ndarray] = {}
    if pelvis_markers is None:
        for side in legs:
            raw[f"{side[0]}_hip"] = _need(rot, _lookup(rot), ms, side, "hip", path)
        return raw
    la, ra, mid_psis = (apply_rotation(v, R) for v in pelvis_markers)
    if hjc == "harrington":
        hips = hjc_harrington(la, ra, mid_psis)
        notes.append("hip joint centres: Harrington et al. 2007 regression (PW, PD)")
    elif hjc == "set":  # a gaitlab.markersets set's per-side 'hip' points (the lab's calibration)
        hips = {side: rot[markersets.CANONICAL["hip"].format(s=side[0].upper())] for side in legs}
        notes.append("hip joint centres: the marker set's own (the lab's calibration in the file)")
    elif hjc == "davis":
        if not hjc_params or "leg_length" not in hjc_params:
            raise InputError(path, "hjc='davis' needs hjc_params['leg_length'] = {'left': m, 'right': m}",
                             field="hjc_params")
        hp = dict(hjc_params)
        hp.setdefault("marker_diameter", marker_diameter)
        unknown = set(hp) - {"leg_length", "asis_trochanter", "inter_asis", "marker_diameter", "theta", "beta"}
        if unknown:
            raise InputError(path, f"hjc_params {sorted(unknown)} not understood; expected leg_length, "
                             "asis_trochanter, inter_asis, marker_diameter, theta, beta", field="hjc_params")
        hips = hjc_davis(la, ra, mid_psis, hp.pop("leg_length"), **hp)
        notes.append("hip joint centres: Davis et al. 1991 regression")
    else:
        raise InputError(path, f"hjc {hjc!r}; expected 'harrington' or 'davis'", field="hjc")
    for side in legs:
        raw[f"{side[0]}_hip"] = hips[side]
    raw["pelvis_ant"] = 0.5 * (la + ra)
    raw["pelvis_post"] = mid_psis
    return raw


def _knee_ankle_centres(raw: dict[str, np.ndarray], rot: Mapping[str, np.ndarray], rl: dict[str, str], ms: str,
                        legs: tuple[str, ...], joint_widths: Mapping[str, Mapping[str, float]] | None,
                        wand_rotations: Mapping[str, Mapping[str, float]] | None, marker_diameter: float, path: Any,
                        notes: list[str], ankle_abadd: Mapping[str, float] | None = None) -> None:
    """Replace the lateral knee / ankle markers in ``raw`` by the joint centres (medial midpoint or chord)."""
    if ms == "pig" and joint_widths is None:
        for side in legs:
            s = side[0]
            for joint in ("knee", "ankle"):
                medial = _get(rot, rl, ms, side, f"{joint}_medial", path, required=False)
                if medial is not None:
                    raw[f"{s}_{joint}"] = 0.5 * (raw[f"{s}_{joint}"] + medial)
                    notes.append(f"{side} {joint} centre: midpoint of the lateral and medial (*_2) markers")
    if joint_widths is None:
        return
    if ms != "pig":
        raise InputError(path, f"joint_widths apply to Plug-in Gait markers, not '{ms}'", field="joint_widths")
    for side in legs:
        s = side[0]
        try:
            kw, aw = float(joint_widths["knee"][side]), float(joint_widths["ankle"][side])
        except (KeyError, TypeError, ValueError):
            raise InputError(path, "joint_widths needs {'knee': {side: m}, 'ankle': {side: m}} for "
                             f"the {side} leg", field="joint_widths") from None
        if not (0.02 < kw < 0.3 and 0.02 < aw < 0.3):
            raise InputError(path, f"{side} knee width {kw} m / ankle width {aw} m; expected 0.02-0.3 m",
                             field="joint_widths")
        thi = _need(rot, rl, ms, side, "thigh_wand", path)
        tib = _need(rot, rl, ms, side, "shank_wand", path)
        beta = {j: float((wand_rotations or {}).get(j, {}).get(side, 0.0)) for j in ("knee", "ankle")}
        raw[f"{s}_knee"] = chord_joint_centre(raw[f"{s}_hip"], thi, raw[f"{s}_knee"], kw / 2 + marker_diameter / 2,
                                              beta["knee"])
        ank = raw[f"{s}_ankle"]
        raw[f"{s}_ankle"] = chord_joint_centre(raw[f"{s}_knee"], tib, ank, aw / 2 + marker_diameter / 2, beta["ankle"])
        abadd = float((ankle_abadd or {}).get(side, 0.0))
        if abadd:
            axis = np.cross(raw[f"{s}_knee"] - ank, raw[f"{s}_ankle"] - ank)
            raw[f"{s}_ankle"] = rotate_about(raw[f"{s}_ankle"], ank, axis, abadd)
    notes.append("knee and ankle centres by the Plug-in Gait chord function (THI / TIB wands, joint widths)")
    if ankle_abadd and any(ankle_abadd.values()):
        notes.append("ankle centres rotated about ANK in the shank's frontal plane (ankle_abadd): "
                     + ", ".join(f"{side} {np.rad2deg(v):+.1f}°" for side, v in ankle_abadd.items()))
    if wand_rotations and any(v for j in wand_rotations.values() for v in j.values()):
        notes.append("chord function with the thigh / shank wand rotation offsets: "
                     + ", ".join(f"{side} {j} {np.rad2deg(v):.1f}°" for j, d in wand_rotations.items()
                                 for side, v in d.items()))


def _legs_seen(raw: dict[str, np.ndarray], rl: dict[str, str], ms: str, legs: tuple[str, ...],
               legs_requested: bool, path: Any, notes: list[str]) -> tuple[str, ...]:
    """The legs whose points are all seen together in some frame (others dropped with a note, or refused)."""
    seen = {side: np.all([np.all(np.isfinite(raw[f"{side[0]}_{r}"]), axis=1) for r in ("hip", *_LEG_ROLES)], axis=0)
            for side in legs}
    blind = [side for side in legs if not seen[side].any()]
    if not blind:
        return legs
    # every marker present somewhere, but never all of one leg in the same frame
    names = {side: sorted({m for r in _LEG_ROLES for m in _side_names(ms, side, r) if m.upper() in rl})
             for side in blind}
    what = "; ".join(f"{side}: {', '.join(names[side])}" for side in blind)
    if legs_requested or len(blind) == len(legs):
        raise InputError(path, f"no frame in which all markers of the leg are seen ({what}); expected each "
                         "leg's markers captured together in some frames", field="markers")
    notes.append(f"leg dropped, its markers are never all seen in one frame ({what})")
    return tuple(s_ for s_ in legs if s_ not in blind)


def _pitch(seg: dict[str, np.ndarray], pitch_from: str, ms: str, path: Any, notes: list[str]
           ) -> tuple[np.ndarray, str]:
    """The base pitch (n,) rad from the trunk or the pelvis segment angle, and which was used."""
    if pitch_from == "auto":
        pitch_from = "trunk" if "hat" in seg else "pelvis"
    if pitch_from == "trunk":
        if "hat" not in seg:
            raise InputError(path, f"pitch_from='trunk' but marker set '{ms}' has no trunk marker here",
                             field="pitch_from")
        return seg["hat"] - _PHI_NEUTRAL["hat"], pitch_from
    if pitch_from == "pelvis":
        if "pelvis" not in seg:
            raise InputError(path, f"pitch_from='pelvis' but marker set '{ms}' has no pelvis markers",
                             field="pitch_from")
        notes.append("pitch from the pelvis (PSIS -> ASIS line); hip angles are pelvis-relative")
        return seg["pelvis"] - _PHI_NEUTRAL["pelvis"], pitch_from
    raise InputError(path, f"pitch_from {pitch_from!r}; expected 'auto', 'trunk' or 'pelvis'", field="pitch_from")


def _assemble(raw: dict[str, np.ndarray], trunk: np.ndarray | None, has_pelvis: bool, legs: tuple[str, ...], ms: str,
              n: int, rate: float, pitch_from: str, foot_offset: Mapping[str, float] | float, R: np.ndarray,
              path: Any, notes: list[str]) -> SagittalKinematics:
    """Segment and joint angles, centres, lengths of the 3-D points ``raw`` (rotated frame, m)."""
    def xz(a: np.ndarray) -> np.ndarray:
        return a[:, [0, 2]]

    centres = {k: xz(raw[f"{side[0]}_{j}"]) for side in legs for j in JOINTS for k in [f"{side[0]}_{j}"]}
    pelvis_pt = np.mean([centres[f"{s[0]}_hip"] for s in legs], axis=0)
    centres["pelvis"] = pelvis_pt
    # proximal -> distal end points of each segment (x, z) m: angles and lengths share them
    ends: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for side in legs:
        s = side[0]
        ends[f"{s}_thigh"] = (centres[f"{s}_hip"], centres[f"{s}_knee"])
        ends[f"{s}_shank"] = (centres[f"{s}_knee"], centres[f"{s}_ankle"])
        ends[f"{s}_foot"] = (xz(raw[f"{s}_heel"]), xz(raw[f"{s}_toe"]))
    if trunk is not None:
        ends["hat"] = (pelvis_pt, xz(trunk))
    seg: dict[str, np.ndarray] = {k: segment_angle(a, b) for k, (a, b) in ends.items()}
    if has_pelvis:
        seg["pelvis"] = segment_angle(xz(raw["pelvis_post"]), xz(raw["pelvis_ant"]))
    seg = {k: _unwrap(v) for k, v in seg.items()}
    pitch, pitch_from = _pitch(seg, pitch_from, ms, path, notes)
    offsets = {side: float(foot_offset[side] if isinstance(foot_offset, Mapping) else foot_offset) for side in legs}
    ja: dict[str, np.ndarray] = {}
    for side in legs:
        s = side[0]
        th_thigh = seg[f"{s}_thigh"] - _PHI_NEUTRAL["thigh"]
        th_shank = seg[f"{s}_shank"] - _PHI_NEUTRAL["shank"]
        th_foot = seg[f"{s}_foot"] - _PHI_NEUTRAL["foot"]
        ja[f"{s}_hip"] = wrap(pitch - th_thigh)
        ja[f"{s}_knee"] = wrap(th_shank - th_thigh)
        ja[f"{s}_ankle"] = wrap(th_shank - th_foot - offsets[side])
    ja = {k: _unwrap(v) for k, v in ja.items()}
    lengths: dict[str, float] = {k: _median_dist(a, b) for k, (a, b) in ends.items()}
    feet = {side: np.stack([raw[f"{side[0]}_ankle"], raw[f"{side[0]}_heel"], raw[f"{side[0]}_toe"]], axis=1)
            for side in legs}
    fpts = {f"{side[0]}_{r}": xz(raw[f"{side[0]}_{r}"]) for side in legs for r in ("heel", "toe")}
    base = np.column_stack([pelvis_pt, pitch])
    return SagittalKinematics(time=np.arange(n) / rate, marker_set=ms, legs=legs, base=base, segment_angles=seg,
                              joint_angles=ja, joint_centres=centres, foot_points=fpts, foot_markers=feet,
                              segment_lengths=lengths, foot_offset=offsets, rotation=R, pitch_from=pitch_from,
                              notes=tuple(notes),
                              joint_centres_3d={f"{s[0]}_{j}": raw[f"{s[0]}_{j}"] for s in legs for j in JOINTS})


def _median_dist(a: np.ndarray, b: np.ndarray) -> float:
    d = np.linalg.norm(b - a, axis=-1)
    return float(np.nanmedian(d)) if np.any(np.isfinite(d)) else float("nan")


def _unwrap(a: np.ndarray) -> np.ndarray:
    """Unwrap an angle series in time across NaN gaps (NaN kept); first valid sample in (-π, π]."""
    a = np.asarray(a, dtype=float)
    ok = np.isfinite(a)
    if ok.all():
        return unwrap(a).copy()
    out = a.copy()
    if ok.sum() > 1:
        out[ok] = unwrap(a[ok])
    return out


def neutral_offsets(static: SagittalKinematics) -> dict[str, float]:
    """Ankle offsets from a static (standing) trial: its median ankle angle per side, rad.

    Pass the result as ``foot_offset`` to :func:`sagittal_kinematics` so that standing is
    ankle 0 (the "static offset" alternative to the heel–toe line at 90°).
    """
    return {side: float(np.nanmedian(static.joint_angles[f"{side[0]}_ankle"]) + static.foot_offset[side])
            for side in static.legs}


def kinematics_from_trial(trial: Any, **options: Any) -> SagittalKinematics:
    """:func:`sagittal_kinematics` of a :class:`gaitlab.trial.Trial` (its markers and point rate)."""
    return sagittal_kinematics(trial.markers, trial.point_rate, path=trial.provenance.get("source"), **options)


#: Heel and toe marker candidates for :func:`foot_angles` (``{p}`` = ``L``/``R``/``L_``/``R_``):
#: Plug-in Gait / Winter (HEE, TOE), ISB / gaitmap (FCC; TOE, else the FM1–FM5 midpoint), leg2d (MT5).
FOOT_HEEL = ("{p}HEE", "{p}FCC")
FOOT_TOE = ("{p}TOE", ("{p}FM1", "{p}FM5"), "{p}MT5")


def foot_pitch(heel: np.ndarray, toe: np.ndarray) -> np.ndarray:
    """Heading-independent sagittal foot angle: φ of the heel -> toe line in its own vertical plane, rad.

    ``φ = atan2(-Δz, |Δ(x, y)|)`` — 0 with the line horizontal, positive toes-down (right-handed
    about the foot's own left axis, as :func:`segment_angle`).  For turning / curved walks
    (gaitmap's 2 × 20 m) where one progression direction does not exist.

    Parameters
    ----------
    heel, toe
        (n, 3) lab positions, m (Z up).
    """
    d = np.asarray(toe, dtype=float) - np.asarray(heel, dtype=float)
    return np.arctan2(-d[:, 2], np.hypot(d[:, 0], d[:, 1]))


def foot_angles(markers: Mapping[str, np.ndarray], path: Any = None) -> dict[str, np.ndarray]:
    """:func:`foot_pitch` per side from whichever heel / toe markers the trial has (:data:`FOOT_HEEL`,
    :data:`FOOT_TOE`).

    Returns
    -------
    ``{"left": (n,), "right": (n,)}`` rad, sides with both markers only.

    Raises
    ------
    InputError
        When neither side has a heel and a toe marker.
    """
    lut = _lookup(markers)

    def find(names: tuple, p: str) -> np.ndarray | None:
        for cand in names:
            group = cand if isinstance(cand, tuple) else (cand,)
            keys = [n.format(p=p).upper() for n in group]
            if all(k in lut for k in keys):
                return np.mean([np.asarray(markers[lut[k]], dtype=float) for k in keys], axis=0)
        return None

    out = {}
    for side, prefixes in (("left", ("L", "L_")), ("right", ("R", "R_"))):
        for p in prefixes:
            heel, toe = find(FOOT_HEEL, p), find(FOOT_TOE, p)
            if heel is not None and toe is not None:
                out[side] = _unwrap(foot_pitch(heel, toe))
                break
    if not out:
        raise InputError(path, "no heel + toe markers (HEE/FCC and TOE/FM1+FM5/MT5) for either foot",
                         field="markers")
    return out


# ----------------------------------------------------------------------------- OpenSim IK


#: OpenSim IK coordinate -> (gaitlab joint key, sign) for gait10dof18musc / gait2354: hip_flexion
#: + = flexion; knee_angle + = extension (coordinate range -120°..+10° in subject01.osim), so
#: knee flexion = -knee_angle; ankle_angle + = dorsiflexion.
OPENSIM_IK_MAP: dict[str, tuple[str, float]] = {
    "hip_flexion_l": ("l_hip", 1.0), "knee_angle_l": ("l_knee", -1.0), "ankle_angle_l": ("l_ankle", 1.0),
    "hip_flexion_r": ("r_hip", 1.0), "knee_angle_r": ("r_knee", -1.0), "ankle_angle_r": ("r_ankle", 1.0),
}


def from_ik_mot(df: Any, *, in_degrees: bool = True, hip_in_pelvis: tuple[float, float] | None = None,
                path: Any = None) -> SagittalKinematics:
    """gaitlab kinematics from an OpenSim IK table (gait10dof18musc / gait2354 coordinates).

    Parameters
    ----------
    df
        pandas DataFrame with ``time`` and the coordinates ``pelvis_tilt``, ``pelvis_tx``,
        ``pelvis_ty``, ``hip_flexion_r/l``, ``knee_angle_r/l``, ``ankle_angle_r/l``, optionally
        ``lumbar_extension`` (the columns of ``subject01_walk_IK.mot``).
    in_degrees
        Angles in degrees (the .mot header ``inDegrees=yes``); translations are m either way.
    hip_in_pelvis
        Optional ``(x, y)`` m of the hip joint centre in the OpenSim pelvis frame (X forward,
        Y up; e.g. ``(-0.0724, -0.0677)`` from subject01.osim ``hip_r``): then ``base`` is the
        hip centre; otherwise the pelvis origin (noted).

    Returns
    -------
    SagittalKinematics
        ``marker_set='opensim'``; joint angles mapped by :data:`OPENSIM_IK_MAP`; ``pitch`` =
        ``-pelvis_tilt`` (OpenSim rotates about its +Z = gaitlab -Y), pelvis-relative hips as in
        OpenSim; ``segment_angles``: ``pelvis`` (= pitch), ``torso`` (pitch - lumbar_extension)
        when present; no joint centres besides ``pelvis`` and no foot points.
    """
    cols = set(df.columns)
    need = {"time", "pelvis_tilt", "pelvis_tx", "pelvis_ty"}
    if not need <= cols:
        raise InputError(path, f"missing columns {sorted(need - cols)}; expected OpenSim IK coordinates",
                         field="columns")
    scale = np.pi / 180.0 if in_degrees else 1.0
    t = df["time"].to_numpy(dtype=float)
    if t.size < 2 or np.any(np.diff(t) <= 0):
        raise InputError(path, "time not strictly increasing; expected sample times", field="time")
    legs = tuple(side for side in SIDES if all(f"{c}_{side[0]}" in cols
                                                   for c in ("hip_flexion", "knee_angle", "ankle_angle")))
    if not legs:
        raise InputError(path, "no complete leg (hip_flexion_*, knee_angle_*, ankle_angle_*); expected "
                         "gait10dof18musc / gait2354 coordinates", field="columns")
    for c in cols:
        v = df[c].to_numpy(dtype=float)
        if not np.all(np.isfinite(v)):
            raise InputError(path, "non-finite values; expected finite coordinates", field=c)
    tilt = df["pelvis_tilt"].to_numpy(dtype=float) * scale
    pitch = -tilt
    x = df["pelvis_tx"].to_numpy(dtype=float)
    z = df["pelvis_ty"].to_numpy(dtype=float)
    notes = ["pitch = -pelvis_tilt (OpenSim +Z = gaitlab -Y); hip angles relative to the pelvis"]
    if hip_in_pelvis is not None:
        hx, hy = hip_in_pelvis
        c, s = np.cos(tilt), np.sin(tilt)  # OpenSim: rotation by tilt about +Z in the X-Y (forward-up) plane
        x = x + c * hx - s * hy
        z = z + s * hx + c * hy
    else:
        notes.append("base = OpenSim pelvis origin (no hip_in_pelvis given)")
    ja = {}
    for name, (key, sign) in OPENSIM_IK_MAP.items():
        if name in cols and key[0] in {s[0] for s in legs}:
            ja[key] = sign * df[name].to_numpy(dtype=float) * scale
    seg = {"pelvis": pitch}
    if "lumbar_extension" in cols:
        seg["torso"] = pitch - df["lumbar_extension"].to_numpy(dtype=float) * scale
    return SagittalKinematics(time=t, marker_set="opensim", legs=legs,
                              base=np.column_stack([x, z, pitch]), segment_angles=seg, joint_angles=ja,
                              joint_centres={"pelvis": np.column_stack([x, z])}, foot_points={}, foot_markers={},
                              segment_lengths={}, foot_offset={s: 0.0 for s in legs}, rotation=np.eye(3),
                              pitch_from="pelvis", notes=tuple(notes))


def plug_in_gait_options(markers: Mapping[str, np.ndarray], measurements: Mapping[str, float],
                         virtual: Mapping[str, np.ndarray] | None = None, legs: tuple[str, ...] = SIDES
                         ) -> tuple[dict[str, Any], list[str]]:
    """Options of :func:`sagittal_kinematics` that reproduce Plug-in Gait's joint centres from what a trial records.

    Parameters
    ----------
    markers
        name -> (n, 3) m (Plug-in Gait marker set).
    measurements
        :attr:`gaitlab.trial.Subject.measurements` (SI): ``leg_length_{side}``, ``asis_trochanter_{side}``,
        ``inter_asis``, ``knee_width_{side}``, ``ankle_width_{side}``, ``marker_diameter``.
    virtual
        Plug-in Gait virtual points, name -> (n, 3) m in the same frame as ``markers`` (``LFEO``: knee centre,
        ``LTIO``: ankle centre), used only when the widths were not recorded.
    legs
        Legs to configure.

    Returns
    -------
    options, notes
        ``hjc="davis"`` with ``hjc_params`` (Plug-in Gait's θ, β) when both leg lengths are recorded;
        ``wand_rotations`` from the recorded thigh / shank rotation offsets (``thigh_rotation_{side}``,
        ``shank_rotation_{side}``; Plug-in Gait's ``{S}ThighRotation`` / ``{S}ShankRotation``);
        ``ankle_abadd`` from ``ankle_abadd_{side}`` (``{S}AnkleAbAdd``) where it is not zero;
        ``joint_widths`` when knee and ankle widths are recorded for every leg, else recovered from the
        virtual points (width = 2 (median |KNE - FEO| - marker radius), the subject measurement Nexus used);
        ``marker_diameter``.  Empty options: markers-only centres (Harrington hip, KNE / ANK).
    """
    lut = _lookup(markers)
    d = float(measurements.get("marker_diameter", PIG_MARKER_DIAMETER_MM * 1e-3))
    opts: dict[str, Any] = {"marker_diameter": d}
    notes: list[str] = []
    m = measurements
    if all(f"leg_length_{s}" in m for s in legs):
        hp: dict[str, Any] = {"leg_length": {s: m[f"leg_length_{s}"] for s in legs},
                              "theta": PIG_DAVIS_THETA_RAD, "beta": PIG_DAVIS_BETA_RAD}
        if all(f"asis_trochanter_{s}" in m for s in legs):
            hp["asis_trochanter"] = {s: m[f"asis_trochanter_{s}"] for s in legs}
        if "inter_asis" in m:
            hp["inter_asis"] = m["inter_asis"]
        opts |= {"hjc": "davis", "hjc_params": hp}
        notes.append("Plug-in Gait hip centres: Davis regression with the recorded leg length"
                     + (", ASIS-trochanter distance" if "asis_trochanter" in hp else "")
                     + (", inter-ASIS distance" if "inter_asis" in hp else ""))
    wands = all(any(n.upper() in lut for n in _side_names("pig", s, r)) for s in legs
                for r in ("thigh_wand", "shank_wand"))
    widths: dict[str, dict[str, float]] = {}
    source = ""
    if all(f"{j}_width_{s}" in m for j in ("knee", "ankle") for s in legs):
        widths = {j: {s: m[f"{j}_width_{s}"] for s in legs} for j in ("knee", "ankle")}
        source = "recorded knee / ankle widths"
    elif virtual:
        vlut = {k.upper(): k for k in virtual}
        rec: dict[str, dict[str, float]] = {"knee": {}, "ankle": {}}
        for s in legs:
            S = _PREFIX["pig"][s]
            for j, marker, centre in (("knee", "KNE", "FEO"), ("ankle", "ANK", "TIO")):
                if f"{S}{marker}" in lut and f"{S}{centre}" in vlut:
                    dist = np.linalg.norm(np.asarray(markers[lut[f"{S}{marker}"]], dtype=float)
                                          - np.asarray(virtual[vlut[f"{S}{centre}"]], dtype=float), axis=1)
                    if np.isfinite(dist).sum() >= 3:
                        w = 2.0 * (float(np.nanmedian(dist)) - d / 2)
                        if 0.02 < w < 0.3:
                            rec[j][s] = w
        if all(s in rec[j] for j in rec for s in legs):
            widths = rec
            source = "knee / ankle widths recovered from the Plug-in Gait virtual points (KNE-FEO, ANK-TIO)"
    if widths and wands:
        opts["joint_widths"] = widths
        notes.append(f"Plug-in Gait knee / ankle centres by the chord function: {source}, marker diameter "
                     f"{d * 1e3:.1f} mm")
        rotations = {j: {s: pig_wand_rotation(m[f"{seg}_rotation_{s}"], s) for s in legs if f"{seg}_rotation_{s}" in m}
                     for j, seg in (("knee", "thigh"), ("ankle", "shank"))}
        if any(rotations.values()):
            opts["wand_rotations"] = rotations
        abadd = {s: ANKLE_ABADD_SIGN[s] * m[f"ankle_abadd_{s}"] for s in legs
                 if abs(m.get(f"ankle_abadd_{s}", 0.0)) > ANKLE_ABADD_ZERO_RAD}
        if abadd:
            opts["ankle_abadd"] = abadd
            notes.append("ankle ab / adduction offsets: the file's {S}AnkleAbAdd "
                         + ", ".join(f"{s} {np.rad2deg(m[f'ankle_abadd_{s}']):+.1f}°" for s in abadd)
                         + " applied as rotations " + ", ".join(f"{s} {np.rad2deg(v):+.1f}°" for s, v in abadd.items())
                         + " (ANKLE_ABADD_SIGN, measured on one pyCGM2 CGM 2.4 file; unverified for Nexus Plug-in "
                         "Gait, whose corpus trials all store 0)")
    elif widths:
        notes.append(f"{source} not used: the thigh / shank wand markers (THI, TIB) are missing")
    return opts, notes


# ============================================================================= routes of the id stage
#: Longest marker gap filled by spline (s); longer gaps are refused.
MAX_GAP_S = 0.1
#: Fewest frames the id stage filters and differentiates (the whole record, a marker's complete run, the
#: longest complete stretch of q; :func:`gaitlab.id_reference` low-passes only runs this long).  No paper
#: gives a minimum: this is gaitlab's floor, the value the stage has used since a718c68.  Its reason: the
#: forward-backward Butterworth pads each end by up to 45 frames (:func:`gaitlab.signal.butter_lowpass`, clipped
#: to n - 1), so a shorter record is mostly padding, and 16 frames at 100 Hz (0.16 s) are already less than one
#: period of a 6 Hz cutoff (the leg2d preset's, :data:`gaitlab.model.presets.PRESETS`).
MIN_FRAMES = 16
#: Longest stretch of a marker used for the residual analysis, s (from the start of its longest complete run):
#: enough strides for a stable cutoff, and the analysis (60 trial filters) stays a fixed cost on long recordings.
RESIDUAL_WINDOW_S = 30.0


@dataclass
class ModelKinematics:
    """The sagittal model fitted to one trial and its kinematics (what inverse dynamics needs).

    Attributes
    ----------
    model : the :class:`gaitlab.model.sagittal.SagittalModel` (segment lengths from the trial).
    q, qd, qdd : (n, nq) coordinates (lab frame after ``rotation``; m, rad) and their time derivatives
        over the analysed ``frames``.
    frames : the analysed frames of the trial.
    cutoff : Hz, the marker (and load) low-pass cutoff; ``cutoff_source`` how it was chosen.
    feet : side -> (n_frames, k, 3) m foot points (every frame of the trial, lab frame after ``rotation``)
        for assigning the plate contacts.
    rotation : (3, 3) applied to the markers (apply it to the plates too), or None (none applied).
    marker_set : 'leg2d', 'pig', 'isb', 'winter'.
    notes : what was assumed.
    centres_3d : ``"l_hip"``, ``"l_knee"``, ``"l_ankle"``, ... -> (n_frames, 3) m, the measured joint centres
        (every frame of the trial, lab frame of the trial, before ``rotation``).
    """

    model: SagittalModel
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    frames: slice
    cutoff: float
    cutoff_source: str
    feet: dict[str, np.ndarray]
    rotation: np.ndarray | None
    marker_set: str
    notes: list[str]
    centres_3d: dict[str, np.ndarray] = field(default_factory=dict)


def has_leg2d_set(markers: Mapping[str, np.ndarray]) -> bool:
    """Whether a trial holds the leg2d / Winter set with a shoulder marker (the chain-coordinates route)."""
    lut = _lookup(markers)
    trunk = [n for s in SIDES for n in _side_names("leg2d", s, "trunk")]
    return bool(legs_with_markers(markers, "leg2d")) and any(n.upper() in lut for n in trunk)


def check_cutoff(cutoff: float, rate: float) -> None:
    """Refuse a cutoff (Hz) outside (0, Nyquist) of ``rate`` (Hz)."""
    if not 0 < cutoff < rate / 2:
        raise InputError(None, f"cutoff {cutoff} Hz; expected between 0 and {rate / 2} Hz (Nyquist)",
                         field="--cutoff")


def model_kinematics(trial: Any, preset: Preset, cutoff: float | None, body_mass: float, path: str | None = None
                     ) -> ModelKinematics:
    """The model and its kinematics for a trial: the leg2d chain route or any other marker set.

    The leg2d / Winter set with a shoulder marker (:func:`has_leg2d_set`) goes through
    :func:`leg2d_kinematics` (filtered markers and their derivatives, exact angle derivatives); every
    other set :func:`sagittal_kinematics` knows through :func:`marker_kinematics`.  ``cutoff`` Hz (None:
    the preset's, or residual analysis); ``body_mass`` kg; ``path`` for messages.
    """
    if has_leg2d_set(trial.markers):
        return leg2d_kinematics(trial, preset, cutoff, body_mass, path)
    if preset.filter == "leg2d":
        raise InputError(path, f"preset {preset.name} needs the leg2d marker set ({{S}}SHO GTRO LEK LM HEE MT5)",
                         field="--preset")
    if cutoff is not None:
        check_cutoff(cutoff, trial.point_rate)
    return marker_kinematics(trial, preset, cutoff, body_mass, path)


# ----------------------------------------------------------------------------- leg2d chain route
Kin = tuple[np.ndarray, np.ndarray, np.ndarray]


def filter_points(t: np.ndarray, points: Mapping[str, np.ndarray], preset: Preset, cutoff: float,
                  path: str | None = None, t0: float = 0.0) -> dict[str, Kin]:
    """Low-pass (n, 2) point trajectories and differentiate them.

    Parameters
    ----------
    t
        (n,) s, uniform for the Butterworth route.
    points
        name -> (n, 2) lab (x, z) m, NaN where missing (gaps already checked).
    preset, cutoff
        Filter choice and cutoff (Hz).
    t0
        Time of the first frame in the original capture, s (the leg2d filter's start-up transient
        depends on absolute time).

    Returns
    -------
    name -> (position m, velocity m/s, acceleration m/s²), each (n, 2).
    """
    rate = 1.0 / float(np.median(np.diff(t)))
    out: dict[str, Kin] = {}
    cols: list[np.ndarray] = []
    for name, xz in points.items():
        ok = np.all(np.isfinite(xz), axis=1)
        if ok.sum() < 8:
            raise InputError(path, f"{int(ok.sum())} valid samples; expected at least 8", field=name)
        if preset.filter == "leg2d":
            y, yd, ydd = leg2d_filter(t[ok] + t0, xz[ok], cutoff)
            if not (ok[0] and ok[-1]):
                raise InputError(path, "missing at the start or end of the record; expected the marker in the "
                                 "first and last frame (leg2d interpolates only inside)", field=name)
            p, v, acc = (np.column_stack([np.interp(t, t[ok], a[:, j]) for j in range(2)]) for a in (y, yd, ydd))
            out[name] = (p, v, acc)
            continue
        if not ok.all():
            xz, unfilled = fill_gaps(xz, int(round(MAX_GAP_S * rate)), name)
            if unfilled:
                a, b = unfilled[0]
                raise InputError(path, f"gap of {b - a} frames at frames {a}-{b} not fillable (longer than "
                                 f"{MAX_GAP_S} s or at an end); expected a continuous marker", field=name)
        cols.append(xz)
    if cols:  # one filter / derivative call for all Butterworth columns
        y = butter_lowpass(np.column_stack(cols), rate, cutoff)
        yd = derivative(y, rate, 1)
        ydd = derivative(yd, rate, 1)  # = derivative(y, rate, 2), without differentiating twice
        for i, name in enumerate(points):
            sl = slice(2 * i, 2 * i + 2)
            out[name] = (y[:, sl], yd[:, sl], ydd[:, sl])
    return out


@dataclass
class MarkerModel:
    """Kinematics and segment geometry measured from the leg2d / Winter markers of one trial.

    ``pelvis``, ``hat_axis`` and the per-leg ``leg_kin`` entries (``knee``, ``ankle``, ``foot_axis``,
    ``foot_com``) are (position m, velocity m/s, acceleration m/s²) triples of (n, 2) lab (x, z) arrays;
    ``lengths`` m; ``foot_com`` (x, z) m in the foot frame.
    """

    legs: tuple[str, ...]
    pelvis: Kin
    hat_axis: Kin
    leg_kin: dict[str, dict[str, Kin]]
    lengths: dict[str, float]
    foot_com: tuple[float, float]
    notes: list[str]


def _leg2d_name(markers: Mapping[str, np.ndarray], side: str, role: str) -> str:
    """The leg2d marker of a role, as spelled in :data:`MARKER_SETS` (upper case)."""
    return _side_names("leg2d", side, role)[0].upper()


def _xz(markers: Mapping[str, np.ndarray], lut: dict[str, str], name: str) -> np.ndarray:
    return np.asarray(markers[lut[name]], dtype=float)[:, [0, 2]]


def marker_model(t: np.ndarray, markers: Mapping[str, np.ndarray], preset: Preset, cutoff: float,
                 path: str | None = None, t0: float = 0.0) -> MarkerModel:
    """Filtered sagittal kinematics of the leg2d / Winter marker set (:data:`MARKER_SETS` ``"leg2d"``).

    Joint centres at the markers: hip = GTRO (mean of both sides when both legs are present; the
    sagittal model has one hip point), knee = LEK, ankle = LM; trunk axis hip -> SHO; foot axis
    HEE -> MT5 with the foot COM at their midpoint (leg2d's definition).
    """
    legs = legs_with_markers(markers, "leg2d")
    if not legs:
        raise InputError(path, f"no complete leg in the marker set {sorted(markers)[:30]}; expected "
                         "{S}GTRO {S}LEK {S}LM {S}HEE {S}MT5 (S = L or R) and a shoulder marker {S}SHO",
                         field="markers")
    lut = _lookup(markers)
    sho = [n for s in SIDES for n in [_leg2d_name(markers, s, "trunk")] if n in lut]
    if not sho:
        raise InputError(path, "no shoulder marker; expected LSHO or RSHO for the trunk axis", field="markers")
    # The hip point and the shoulder are used only as the mean of the two sides' markers: the filters are
    # linear, so the mean is filtered (and gap-filled) instead of each marker -- two series fewer per pair.
    # The series' name lists the markers it averages, e.g. "LGTRO+RGTRO".
    gtro = [_leg2d_name(markers, s, "hip") for s in legs]
    pts = {}
    for group in (sho, gtro):
        xz = [_xz(markers, lut, name) for name in group]
        pts["+".join(group)] = xz[0] if len(xz) == 1 else 0.5 * (xz[0] + xz[1])
    role = {s: {r: _leg2d_name(markers, s, r) for r in _LEG_ROLES} for s in legs}
    for name in [role[s][r] for s in legs for r in _LEG_ROLES]:
        pts[name] = _xz(markers, lut, name)
    k = filter_points(t, pts, preset, cutoff, path, t0)
    pelvis = k["+".join(gtro)]
    shoulder = k["+".join(sho)]
    leg_kin = {}
    lengths: dict[str, list[float]] = {"thigh": [], "shank": [], "foot": []}
    com = []
    for s in legs:
        knee, ankle, heel, toe = (k[role[s][r]] for r in _LEG_ROLES)
        leg_kin[s] = {"knee": knee, "ankle": ankle, "foot_axis": _kin_diff(toe, heel),
                      "foot_com": (0.5 * (toe[0] + heel[0]), 0.5 * (toe[1] + heel[1]), 0.5 * (toe[2] + heel[2]))}
        lengths["thigh"].append(_mean_length(knee[0] - pelvis[0]))
        lengths["shank"].append(_mean_length(ankle[0] - knee[0]))
        u = leg_kin[s]["foot_axis"][0]
        u_len = np.hypot(u[:, 0], u[:, 1])
        lengths["foot"].append(float(u_len.mean()))
        mid = leg_kin[s]["foot_com"][0] - ankle[0]
        # lab -> foot frame (X along heel -> MT5): rotate(atan2(u_z, u_x), mid) with cos, sin = u / |u|
        ex, ez = u[:, 0] / u_len, u[:, 1] / u_len
        com.append(np.array([(mid[:, 0] * ex + mid[:, 1] * ez).mean(), (mid[:, 1] * ex - mid[:, 0] * ez).mean()]))
    out_lengths = {"hat": _mean_length(shoulder[0] - pelvis[0])}
    out_lengths |= {n: float(np.mean(v)) for n, v in lengths.items()}
    notes = []
    if len(legs) == 2:
        notes.append("hip point = mean of LGTRO and RGTRO (the sagittal model has one hip point)")
    return MarkerModel(legs=legs, pelvis=pelvis, hat_axis=_kin_diff(shoulder, pelvis), leg_kin=leg_kin,
                       lengths=out_lengths, foot_com=tuple(np.mean(com, axis=0)), notes=notes)


def _mean_length(d: np.ndarray) -> float:
    """Mean length of (n, 2) vectors."""
    return float(np.hypot(d[:, 0], d[:, 1]).mean())


def _kin_diff(a: Kin, b: Kin) -> Kin:
    return a[0] - b[0], a[1] - b[1], a[2] - b[2]


def leg2d_kinematics(trial: Any, preset: Preset, cutoff: float | None, body_mass: float, path: str | None = None
                     ) -> ModelKinematics:
    """The leg2d chain route: filtered markers with derivatives -> :func:`gaitlab.model.sagittal.chain_coordinates`.

    Every frame is analysed; no progression rotation (the leg2d text is sagittal).  ``cutoff`` Hz (None:
    the preset's, else residual analysis for the Butterworth filter, 6 Hz for leg2d's).
    """
    t = trial.time
    lut = _lookup(trial.markers)
    if preset.filter == "butterworth" and cutoff is None and not preset.cutoff:
        fc, source = _marker_cutoff(_filled(trial), trial.point_rate, None, path)
    elif preset.filter == "butterworth":
        fc = float(cutoff) if cutoff is not None else float(preset.cutoff or 0.0)
        source = "given" if cutoff is not None else "preset"
    else:
        fc = float(cutoff) if cutoff is not None else float(preset.cutoff or 6.0)
        source = "given" if cutoff is not None else "preset"
    check_cutoff(fc, trial.point_rate)
    mm = marker_model(t, trial.markers, preset, fc, path, trial.start_time)
    params = segment_parameters(float(body_mass), mm.lengths, foot_com=mm.foot_com, table=preset.table, path=path)
    model = build_model(params, legs=mm.legs, sliding=preset.sliding, com_follows_length=preset.com_follows_length)
    q, qd, qdd = chain_coordinates(model, mm.pelvis, mm.hat_axis, mm.leg_kin)
    feet = {s: np.stack([np.asarray(trial.markers[lut[_leg2d_name(trial.markers, s, r)]], dtype=float)
                         for r in ("ankle", "heel", "toe")], axis=1) for s in mm.legs}
    centres = {f"{s[0]}_{j}": np.asarray(trial.markers[lut[_leg2d_name(trial.markers, s, r)]], dtype=float)
               for s in mm.legs for j, r in (("hip", "hip"), ("knee", "knee"), ("ankle", "ankle"))}
    return ModelKinematics(model=model, q=q, qd=qd, qdd=qdd, frames=slice(None), cutoff=float(fc),
                           cutoff_source=source, feet=feet, rotation=None, marker_set="leg2d", notes=list(mm.notes),
                           centres_3d=centres)


# ----------------------------------------------------------------------------- any marker set
def smooth_markers(filled: Mapping[str, np.ndarray], rate: float, cutoff: float) -> dict[str, np.ndarray]:
    """Butterworth low-pass (:func:`gaitlab.signal.butter_lowpass`) of gap-filled (n, 3) m markers.

    Markers complete over the whole record are filtered together in one call; the others run by run
    of valid frames (runs shorter than :data:`MIN_FRAMES` stay NaN).  Keeps the input's marker order.
    """
    n = next(iter(filled.values())).shape[0] if filled else 0
    smooth = {}
    whole: list[str] = []  # markers complete over the whole record: filtered together in one call
    for k, f in filled.items():
        ok = np.isfinite(f[:, 0] + f[:, 1] + f[:, 2])  # all three coordinates finite
        if ok.all() and n >= MIN_FRAMES:
            whole.append(k)
            continue
        out = np.full_like(f, np.nan)
        for a, b in find_gaps(~ok):  # runs of valid frames
            if b - a >= MIN_FRAMES:
                out[a:b] = butter_lowpass(f[a:b], rate, cutoff)
        smooth[k] = out
    if whole:  # columns are filtered independently: the same as one call per marker
        y = butter_lowpass(np.column_stack([filled[k] for k in whole]), rate, cutoff)
        smooth |= {k: np.ascontiguousarray(y[:, 3 * i:3 * i + 3]) for i, k in enumerate(whole)}
        smooth = {k: smooth[k] for k in filled}  # the file's marker order
    return smooth


def _filled(trial: Any) -> dict[str, np.ndarray]:
    """The trial's markers (n, 3) m with gaps up to :data:`MAX_GAP_S` filled (:func:`gaitlab.signal.fill_gaps`)."""
    rate = float(trial.point_rate)
    return {k: fill_gaps(np.asarray(v, dtype=float), int(round(MAX_GAP_S * rate)), k)[0]
            for k, v in trial.markers.items()}


def _marker_cutoff(filled: Mapping[str, np.ndarray], rate: float, cutoff: float | None, path: str | None
                   ) -> tuple[float, str]:
    """The cutoff (Hz) and its source: given, or gaitlab's one rule, :func:`gaitlab.signal.residual_cutoff` of
    the (x, z) of every marker of the trial (every route)."""
    if cutoff is not None:
        return float(cutoff), "given"
    return residual_cutoff({k: f[:, [0, 2]] for k, f in filled.items()}, rate, window_s=RESIDUAL_WINDOW_S,
                           path=path), "residual analysis"


def _hat_length(kin: SagittalKinematics, lengths: dict[str, float], height: float | None) -> str | None:
    """Fill in the HAT length (m) from Winter's height fractions when no trunk marker measured it; the note."""
    if "hat" in lengths:
        return None
    # Winter's height fractions: HAT (hip -> shoulder) from the subject height, or from the measured hip height
    f = WINTER_HEIGHT_FRACTIONS
    hip_z = float(np.nanmedian(kin.joint_centres["pelvis"][:, 1]))
    lengths["hat"] = (f["shoulder"] - f["hip"]) * (height if height else hip_z / f["hip"])
    return (f"no trunk marker: HAT length {lengths['hat']:.3f} m from Winter's height fractions "
            f"({'subject height' if height else 'hip height'}; only the base residual depends on it)")


def _complete_frames(q: np.ndarray, path: str | None) -> slice:
    """Longest run of frames where every coordinate of ``q`` (n, nq) is finite (at least :data:`MIN_FRAMES`)."""
    ok = np.all(np.isfinite(q), axis=1)
    runs = find_gaps(~ok)
    if not runs:
        raise InputError(path, "no frame with all joint angles defined; expected complete leg markers",
                         field="markers")
    a, b = max(runs, key=lambda r: r[1] - r[0])
    if b - a < MIN_FRAMES:
        raise InputError(path, f"longest complete stretch is {b - a} frames; expected at least {MIN_FRAMES}",
                         field="markers")
    return slice(a, b)


def marker_kinematics(trial: Any, preset: Preset, cutoff: float | None, body_mass: float, path: str | None = None
                      ) -> ModelKinematics:
    """Kinematics of any marker set :func:`sagittal_kinematics` knows (Plug-in Gait, Winter, ISB, ...).

    Markers are gap-filled (<= :data:`MAX_GAP_S`) and low-passed (:func:`smooth_markers`);
    :func:`sagittal_kinematics` gives q (Plug-in Gait: with :func:`plug_in_gait_options`); the model's hip, knee
    and ankle slide onto the measured centres (:data:`gaitlab.model.presets.MARKER_SLIDING`); velocities and
    accelerations by central differences of the unwrapped q.  The analysed
    frames are the longest run where every coordinate is finite.
    """
    rate = float(trial.point_rate)
    n = trial.n_frames
    filled = _filled(trial)
    notes: list[str] = []
    fc, source = _marker_cutoff(filled, rate, cutoff, path)
    smooth = smooth_markers(filled, rate, fc)
    options: dict[str, Any] = {}
    sliding: tuple[str, ...] = MARKER_SLIDING
    seen = [k for k, v in smooth.items() if np.isfinite(v[:, 0] + v[:, 1] + v[:, 2]).any()]
    if seen and detect_marker_set(seen) == "pig":
        virtual = {k: v for k, v in trial.model_outputs.items() if trial.model_units.get(k) == "m"}
        legs = legs_with_markers({k: smooth[k] for k in seen}, "pig")
        options, pig_notes = plug_in_gait_options({k: smooth[k] for k in seen}, trial.subject.measurements,
                                                  virtual, legs)
        notes += pig_notes
        sliding = PIG_SLIDING
    notes.append("the model's hip, knee and ankle follow the measured joint centres (sliding joints), as Plug-in "
                 "Gait's segments do")
    kin = sagittal_kinematics(smooth, rate, path=path, **options)
    lengths = kin.model_lengths()
    note = _hat_length(kin, lengths, trial.subject.height)
    if note:
        notes.append(note)
    params = segment_parameters(body_mass, lengths, foot_com=kin.foot_com(), table=preset.table, path=path)
    model = build_model(params, legs=kin.legs, sliding=sliding)
    q = kin.to_q(model)
    frames = _complete_frames(q, path)
    if (frames.start, frames.stop) != (0, n):
        notes.append(f"analysed frames {frames.start}-{frames.stop} of {n} (markers incomplete elsewhere)")
    qq = unwrap(q[frames])
    qd = derivative(qq, rate, 1)
    qdd = derivative(qd, rate, 1)  # = derivative(qq, rate, 2)
    notes += list(kin.notes)
    return ModelKinematics(model=model, q=qq, qd=qd, qdd=qdd, frames=frames, cutoff=float(fc), cutoff_source=source,
                           feet=kin.foot_markers, rotation=kin.rotation, marker_set=kin.marker_set, notes=notes,
                           centres_3d={k: v @ kin.rotation for k, v in kin.joint_centres_3d.items()})
