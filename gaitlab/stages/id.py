"""Stage ``id``: sagittal 7-link inverse dynamics (files -> files).

``run(input, outdir, *, mass=None, cutoff=None, prosthesis_side=None, preset=None, format=None,
coordinates=None, external_loads=None, osim=None, reference=None)``

Input: a C3D, a gaitlab trial directory, a leg2d text file (anything
:func:`gaitlab.io.read.read_trial` reads) with the leg2d / Winter marker set per side
(``{S}SHO {S}GTRO {S}LEK {S}LM {S}HEE {S}MT5``, S = L / R; at least one complete leg), or the
OpenSim route (``coordinates`` .mot + ``external_loads`` .xml + ``osim``, computed by
:func:`gaitlab.opensim_id.run_opensim_id`).

Processing (gaitlab defaults, preset ``"gaitlab"``): marker gaps up to 0.1 s filled by cubic
spline; cutoff by Winter's residual analysis on the marker coordinates unless given; markers and
the foot loads (force and moment about the lab origin) low-passed with the same zero-lag 2nd-order
Butterworth (Winter-corrected cutoff); velocities and accelerations of the filtered markers by
central differences; segment angles, joint centres and exact angle derivatives from them
(:func:`gaitlab.model.sagittal.chain_coordinates`); segment lengths = mean marker distances;
Winter's segment table scaled by body mass; rigid segments; each force-plate contact assigned to
the foot nearest its COP; batched Pinocchio ID (:func:`gaitlab.dynamics.inverse_dynamics`).

Presets reproducing leg2d (van den Bogert, csu-hmc/GaitAnalysisToolKit ``leg2d.m``):
``"leg2d"`` — its documented method: leg2d's filter-with-derivatives at 6 Hz on markers and
plate channels, joint centres at the markers (sliding knee / ankle joints), COMs where the markers
put them in every frame (fraction of the instantaneous thigh / shank length, heel–MT5 midpoint;
COM sliders); ``"leg2d-refresults"`` — the configuration
that reproduces the stored ``leg2d_refresults.mat`` (4 Hz, and the foot's mass fraction and radius
of gyration on thigh and shank; see ``docs/methods/inverse_dynamics.md``).

Outputs in ``outdir``: ``joints.csv`` (``time`` s from the first frame, then
``{side}_{joint}_{angle,velocity,moment,power}`` — rad, rad/s, N·m internal extensor +, W — for
the sides present), ``events.csv`` (``time, side, label, source``), ``results.json``,
``moments.png``, ``powers.png`` (and ``prosthesis.png`` with ``prosthesis_side``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gaitlab.errors import InputError
from gaitlab.model.anthropometry import WINTER_HEIGHT_FRACTIONS, WINTER_SEGMENTS, TableRow

#: Robotica 2023 (Rostami Barooji et al.) §6.2: the prosthesis adds about 0.5 kg to the leg.
PROSTHESIS_EXTRA_MASS_KG = 0.5
#: Robotica 2023 Table VII: moments of inertia of the prosthesis links about their COM, kg·m².
#: The table's labels and subscripts disagree (row "prosthesis foot" carries I_ps = 0.139, row
#: "prosthesis shank with residual limb" I_pf = 0.008); gaitlab follows the subscripts
#: (ps = prosthesis shank, pf = prosthesis foot), the physically plausible reading.
PROSTHESIS_INERTIA_KGM2 = {"shank": 0.139, "foot": 0.008}
#: Robotica 2023 §6.3 / Fig. 30-31: swing-phase peak change with the prosthesis, %.
ROBOTICA_SWING_CHANGE_PCT = {"knee_moment": 25.0, "hip_moment": 20.0, "power": 20.0}
#: leg2d test tolerance of issue 3 §6a: RMS of each joint moment against leg2d_refresults, N·m/kg.
LEG2D_RMS_TOLERANCE = 0.05
#: The segment table that reproduces leg2d_refresults.mat: thigh and shank with the *foot's* mass
#: fraction and radius of gyration (0.0145, 0.475), their own COM fraction (0.433).  Measured here:
#: with it, leg2d's equations reproduce the stored moments and joint forces to 2e-13 (with Winter's
#: 0.100 / 0.323 and 0.0465 / 0.302 they do not: hip differs by up to 0.22 N·m/kg).
LEG2D_REFRESULTS_TABLE = {
    "hat": WINTER_SEGMENTS["hat"],
    "thigh": TableRow(0.0145, 0.433, 0.475, "GTR-KJC (as refresults.mat was generated)"),
    "shank": TableRow(0.0145, 0.433, 0.475, "KJC-LMAL (as refresults.mat was generated)"),
    "foot": WINTER_SEGMENTS["foot"],
}
#: Tolerance of the synthetic-truth check, N·m RMS per joint (filtering and finite differences of a
#: 100 Hz C3D; measured 0.5-2.1 N·m on data/demo).
SYNTH_RMS_TOLERANCE_NM = 3.0
#: Joints of the Plug-in Gait route that follow the measured joint centres: PiG's moment arms are its own joint
#: centres in every frame; a rigid chain moves them by the segment-length changes (measured on PlugInC3D.c3d:
#: right ankle stance RMS vs PiG 0.21 N·m/kg rigid, 0.09 sliding).
PIG_SLIDING = ("knee", "ankle")
#: Issue 3 §6c: gaitlab's sagittal ankle moment vs the Plug-in Gait moment stored in the file, stance.
PIG_ANKLE_R_MIN = 0.95
PIG_ANKLE_RMS_MAX_NM_KG = 0.15
#: |Fz| above which a foot counts as loaded (stance with measured GRF) in the Plug-in Gait comparison, N.
PIG_STANCE_FZ_N = 20.0
#: Longest marker gap filled by spline (s); longer gaps are refused.
MAX_GAP_S = 0.1
SIDE_LETTERS = {"left": "L", "right": "R"}
JOINTS = ("hip", "knee", "ankle")
QUANTITIES = ("angle", "velocity", "moment", "power")


@dataclass(frozen=True)
class Preset:
    """Processing choices of one ID configuration (serialised into results.json)."""

    name: str
    filter: str                       # "butterworth" (gaitlab.signal) or "leg2d" (gaitlab.dynamics.leg2d_filter)
    cutoff: float | None              # Hz; None -> residual analysis
    sliding: tuple[str, ...]          # joints following the measured joint centres
    com_follows_length: bool
    table: dict[str, TableRow] = field(default_factory=lambda: dict(WINTER_SEGMENTS))
    note: str = ""

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "filter": self.filter, "cutoff": self.cutoff, "sliding": list(self.sliding),
                "com_follows_length": self.com_follows_length,
                "table": {k: {"mass": v.mass, "com": v.com, "gyration": v.gyration} for k, v in self.table.items()},
                "note": self.note}


PRESETS: dict[str, Preset] = {
    "gaitlab": Preset("gaitlab", "butterworth", None, (), False,
                      note="residual-analysis cutoff, 2nd-order dual-pass Butterworth (Winter-corrected) on markers "
                           "and loads, central differences, rigid segments (Robotica §6.1)"),
    "leg2d": Preset("leg2d", "leg2d", 6.0, ("knee", "ankle"), True,
                    note="leg2d.m as documented (test_leg2d.m: 6 Hz; Winter table)"),
    "leg2d-refresults": Preset("leg2d-refresults", "leg2d", 4.0, ("knee", "ankle"), True, dict(LEG2D_REFRESULTS_TABLE),
                               note="reproduces leg2d_refresults.mat: 4 Hz and foot mass/gyration fractions on "
                                    "thigh and shank (measured, see docs/methods/inverse_dynamics.md)"),
}


# ============================================================================ kinematics
Kin = tuple[np.ndarray, np.ndarray, np.ndarray]


def legs_present(markers: dict[str, np.ndarray]) -> list[str]:
    """Sides with a complete leg2d-style leg (GTRO, LEK, LM, HEE, MT5)."""
    names = {k.upper() for k in markers}
    return [s for s, S in SIDE_LETTERS.items()
            if all(f"{S}{m}" in names for m in ("GTRO", "LEK", "LM", "HEE", "MT5"))]


def _marker(markers: dict[str, np.ndarray], name: str) -> np.ndarray:
    lut = {k.upper(): k for k in markers}
    return np.asarray(markers[lut[name]], dtype=float)


def filter_points(t: np.ndarray, points: dict[str, np.ndarray], preset: Preset, cutoff: float,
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
    from gaitlab.dynamics import leg2d_filter
    from gaitlab.signal import butter_lowpass, derivative, fill_gaps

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
            out[name] = tuple(np.column_stack([np.interp(t, t[ok], a[:, j]) for j in range(2)]) for a in (y, yd, ydd))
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


#: Longest stretch of a record used for the residual analysis, s (centred): enough strides for a stable
#: cutoff, and the analysis (60 trial filters) stays a fixed cost on long recordings.
RESIDUAL_WINDOW_S = 30.0


def choose_cutoff(t: np.ndarray, points: dict[str, np.ndarray]) -> float:
    """Winter residual analysis over the marker coordinates (median of per-column cutoffs), Hz.

    Uses at most :data:`RESIDUAL_WINDOW_S` of the record (the middle part).
    """
    from gaitlab.signal import fill_gaps, residual_analysis

    rate = 1.0 / float(np.median(np.diff(t)))
    n = t.size
    m = min(n, int(RESIDUAL_WINDOW_S * rate))
    win = slice((n - m) // 2, (n - m) // 2 + m)
    cols = []
    for name, xz in points.items():
        filled, _ = fill_gaps(xz[win], int(round(MAX_GAP_S * rate)), name)
        if np.all(np.isfinite(filled)):
            cols.append(filled)
    if not cols:
        raise InputError(None, "no gap-free joint marker for the residual analysis; pass --cutoff HZ", field="--cutoff")
    fc, _, _ = residual_analysis(np.column_stack(cols), rate)
    return float(fc)


@dataclass
class MarkerModel:
    """Kinematics and segment geometry measured from the markers of one trial."""

    legs: tuple[str, ...]
    pelvis: Kin
    hat_axis: Kin
    leg_kin: dict[str, dict[str, Kin]]
    lengths: dict[str, float]
    foot_com: tuple[float, float]
    notes: list[str]


def marker_model(t: np.ndarray, markers: dict[str, np.ndarray], preset: Preset, cutoff: float,
                 path: str | None = None, t0: float = 0.0) -> MarkerModel:
    """Filtered sagittal kinematics of the leg2d / Winter marker set.

    Joint centres at the markers: hip = GTRO (mean of both sides when both legs are present; the
    sagittal model has one hip point), knee = LEK, ankle = LM; trunk axis hip -> SHO; foot axis
    HEE -> MT5 with the foot COM at their midpoint (leg2d's definition).
    """
    legs = tuple(legs_present(markers))
    if not legs:
        raise InputError(path, f"no complete leg in the marker set {sorted(markers)[:30]}; expected "
                         "{S}GTRO {S}LEK {S}LM {S}HEE {S}MT5 (S = L or R) and a shoulder marker {S}SHO",
                         field="markers")
    names = {k.upper() for k in markers}
    sho = [f"{S}SHO" for S in ("L", "R") if f"{S}SHO" in names]
    if not sho:
        raise InputError(path, "no shoulder marker; expected LSHO or RSHO for the trunk axis", field="markers")
    # The hip point and the shoulder are used only as the mean of the two sides' markers: the filters are
    # linear, so the mean is filtered (and gap-filled) instead of each marker -- two series fewer per pair.
    # The series' name lists the markers it averages, e.g. "LGTRO+RGTRO".
    gtro = [f"{SIDE_LETTERS[s]}GTRO" for s in legs]
    pts = {}
    for group in (sho, gtro):
        xz = [_marker(markers, name)[:, [0, 2]] for name in group]
        pts["+".join(group)] = xz[0] if len(xz) == 1 else 0.5 * (xz[0] + xz[1])
    for name in [f"{SIDE_LETTERS[s]}{m}" for s in legs for m in ("LEK", "LM", "HEE", "MT5")]:
        pts[name] = _marker(markers, name)[:, [0, 2]]
    k = filter_points(t, pts, preset, cutoff, path, t0)

    def length(d: np.ndarray) -> float:  # mean length of (n, 2) vectors
        return float(np.hypot(d[:, 0], d[:, 1]).mean())

    def diff(a: Kin, b: Kin) -> Kin:
        return tuple(x - y for x, y in zip(a, b, strict=True))

    pelvis = k["+".join(gtro)]
    shoulder = k["+".join(sho)]
    leg_kin = {}
    L = {"thigh": [], "shank": [], "foot": []}
    com = []
    for s in legs:
        S = SIDE_LETTERS[s]
        leg_kin[s] = {"knee": k[f"{S}LEK"], "ankle": k[f"{S}LM"], "foot_axis": diff(k[f"{S}MT5"], k[f"{S}HEE"]),
                      "foot_com": tuple(0.5 * (a + b) for a, b in zip(k[f"{S}MT5"], k[f"{S}HEE"], strict=True))}
        L["thigh"].append(length(k[f"{S}LEK"][0] - pelvis[0]))
        L["shank"].append(length(k[f"{S}LM"][0] - k[f"{S}LEK"][0]))
        u = leg_kin[s]["foot_axis"][0]
        u_len = np.hypot(u[:, 0], u[:, 1])
        L["foot"].append(float(u_len.mean()))
        mid = leg_kin[s]["foot_com"][0] - k[f"{S}LM"][0]
        # lab -> foot frame (X along heel -> MT5): rotate(atan2(u_z, u_x), mid) with cos, sin = u / |u|
        ex, ez = u[:, 0] / u_len, u[:, 1] / u_len
        com.append(np.array([(mid[:, 0] * ex + mid[:, 1] * ez).mean(), (mid[:, 1] * ex - mid[:, 0] * ez).mean()]))
    lengths = {"hat": length(shoulder[0] - pelvis[0])}
    lengths |= {n: float(np.mean(v)) for n, v in L.items()}
    notes = []
    if len(legs) == 2:
        notes.append("hip point = mean of LGTRO and RGTRO (the sagittal model has one hip point)")
    return MarkerModel(legs=legs, pelvis=pelvis, hat_axis=diff(shoulder, pelvis), leg_kin=leg_kin,
                       lengths=lengths, foot_com=tuple(np.mean(com, axis=0)), notes=notes)


def generic_kinematics(trial: Any, preset: Preset, cutoff: float | None, body_mass: float, path: str | None
                       ) -> tuple[Any, ...]:
    """Kinematics of any marker set :mod:`gaitlab.kinematics` knows (Plug-in Gait, Winter, ISB, ...).

    Markers are gap-filled (<= 0.1 s) and low-passed (Butterworth); :func:`gaitlab.kinematics.sagittal_kinematics`
    gives q; velocities and accelerations by central differences of the unwrapped q.  The analysed frames are
    the longest run where every coordinate is finite.

    Returns
    -------
    model, q, qd, qdd, frames (slice), cutoff (Hz), cutoff source, feet (side -> (n, k, 3) m), rotation, notes
    """
    from gaitlab.kinematics import detect_marker_set, legs_with_markers, plug_in_gait_options, sagittal_kinematics
    from gaitlab.model.anthropometry import segment_parameters
    from gaitlab.model.sagittal import build_model
    from gaitlab.signal import butter_lowpass, derivative, fill_gaps, find_gaps, unwrap

    rate = float(trial.point_rate)
    n = trial.n_frames
    filled = {}
    for k, v in trial.markers.items():
        f, _ = fill_gaps(np.asarray(v, dtype=float), int(round(MAX_GAP_S * rate)), k)
        filled[k] = f
    notes: list[str] = []
    if cutoff is None:
        from gaitlab.signal import residual_cutoffs

        # per marker: its longest complete stretch (at most RESIDUAL_WINDOW_S, at least 1 s); the markers
        # sharing a stretch are analysed in one call (columns are independent), each marker's cutoff is the
        # median of its x and z cutoffs
        windows: dict[tuple[int, int], list[np.ndarray]] = {}
        for f in filled.values():
            ok = np.all(np.isfinite(f), axis=1)
            runs = find_gaps(~ok)
            if not runs:
                continue
            a, b = max(runs, key=lambda r: r[1] - r[0])
            if b - a < max(32, int(rate)):
                continue
            b = min(b, a + int(RESIDUAL_WINDOW_S * rate))
            windows.setdefault((a, b), []).append(f[a:b][:, [0, 2]])
        cuts = []
        for xz in windows.values():
            chosen = residual_cutoffs(np.column_stack(xz), rate)[0]
            cuts += [float(np.median(chosen[2 * i:2 * i + 2])) for i in range(len(xz))]
        if not cuts:
            raise InputError(path, "no marker with 1 s of gap-free data for the residual analysis; pass --cutoff HZ",
                             field="--cutoff")
        fc = float(np.median(cuts))
        source = "residual analysis"
    else:
        fc, source = float(cutoff), "given"
    smooth = {}
    whole: list[str] = []  # markers complete over the whole record: filtered together in one call
    for k, f in filled.items():
        ok = np.isfinite(f[:, 0] + f[:, 1] + f[:, 2])  # all three coordinates finite
        if ok.all() and n >= 16:
            whole.append(k)
            continue
        out = np.full_like(f, np.nan)
        for a, b in find_gaps(~ok):  # runs of valid frames
            if b - a >= 16:
                out[a:b] = butter_lowpass(f[a:b], rate, fc)
        smooth[k] = out
    if whole:  # columns are filtered independently: the same as one call per marker
        y = butter_lowpass(np.column_stack([filled[k] for k in whole]), rate, fc)
        smooth |= {k: np.ascontiguousarray(y[:, 3 * i:3 * i + 3]) for i, k in enumerate(whole)}
        smooth = {k: smooth[k] for k in filled}  # the file's marker order
    options: dict[str, Any] = {}
    sliding: tuple[str, ...] = preset.sliding
    seen = [k for k, v in smooth.items() if np.isfinite(v[:, 0] + v[:, 1] + v[:, 2]).any()]
    if seen and detect_marker_set(seen) == "pig":
        virtual = {k: v for k, v in trial.model_outputs.items() if trial.model_units.get(k) == "m"}
        legs = legs_with_markers({k: smooth[k] for k in seen}, "pig")
        options, pig_notes = plug_in_gait_options({k: smooth[k] for k in seen}, trial.subject.measurements,
                                                  virtual, legs)
        notes += pig_notes
        sliding = PIG_SLIDING
        notes.append("Plug-in Gait route: knee and ankle joints follow the measured joint centres (sliding), as "
                     "Plug-in Gait's segments do")
    kin = sagittal_kinematics(smooth, rate, path=path, **options)
    lengths = kin.model_lengths()
    if "hat" not in lengths:
        # Winter's height fractions: HAT (hip -> shoulder) from the subject height, or from the measured hip height
        f = WINTER_HEIGHT_FRACTIONS
        h = trial.subject.height
        hip_z = float(np.nanmedian(kin.joint_centres["pelvis"][:, 1]))
        lengths["hat"] = (f["shoulder"] - f["hip"]) * (h if h else hip_z / f["hip"])
        notes.append(f"no trunk marker: HAT length {lengths['hat']:.3f} m from Winter's height fractions "
                     f"({'subject height' if h else 'hip height'}; only the base residual depends on it)")
    params = segment_parameters(body_mass, lengths, foot_com=kin.foot_com(), table=preset.table, path=path)
    model = build_model(params, legs=kin.legs, sliding=sliding)
    q = kin.to_q(model)
    ok = np.all(np.isfinite(q), axis=1)
    runs = [(a, b) for a, b in find_gaps(~ok)]
    if not runs:
        raise InputError(path, "no frame with all joint angles defined; expected complete leg markers",
                         field="markers")
    a, b = max(runs, key=lambda r: r[1] - r[0])
    if b - a < 16:
        raise InputError(path, f"longest complete stretch is {b - a} frames; expected at least 16", field="markers")
    if (a, b) != (0, n):
        notes.append(f"analysed frames {a}-{b} of {n} (markers incomplete elsewhere)")
    frames = slice(a, b)
    qq = unwrap(q[frames])
    qd = derivative(qq, rate, 1)
    qdd = derivative(qd, rate, 1)  # = derivative(qq, rate, 2)
    notes += list(kin.notes)
    return model, qq, qd, qdd, frames, float(fc), source, kin.foot_markers, kin.rotation, notes, kin.marker_set


# ============================================================================ loads
def foot_loads(trial: Any, legs: tuple[str, ...], t: np.ndarray, preset: Preset, cutoff: float,
               path: str | None = None, feet: dict[str, np.ndarray] | None = None,
               rotation: np.ndarray | None = None, frames: slice = slice(None)) -> tuple[dict, list[dict], list[str]]:
    """Ground loads per foot, filtered like the markers.

    ``feet``: side -> (n, k, 3) m foot points for the assignment (default the LM / HEE / MT5 markers);
    ``rotation``: (3, 3) applied to the plates first (the kinematics' progression rotation);
    ``frames``: the analysed frames (``t`` is ``trial.time[frames]``).

    Returns
    -------
    loads, contacts, notes
        ``{side: FootLoad}`` (lab frame; force N, moment N·m about the lab origin), the contact log of
        :func:`gaitlab.dynamics.assign_loads`, notes.
    """
    from gaitlab.dynamics import FootLoad, assign_loads, contacts, leg2d_filter
    from gaitlab.signal import butter_lowpass

    n = trial.n_frames
    notes: list[str] = []
    fmt = trial.provenance.get("format")
    if preset.filter == "leg2d" and fmt == "leg2d" and {"FP2.ForX", "FP2.ForY", "FP2.MomZ"} <= set(trial.analogs):
        # leg2d filters the raw plate channels (moment about the lab origin) -- keep their unloaded samples
        raw = np.column_stack([trial.analogs["FP2.ForX"], trial.analogs["FP2.ForY"], -trial.analogs["FP2.MomZ"]])
        side = legs[0]
        loads = {s: FootLoad.zeros(n) for s in legs}
        loads[side] = FootLoad(force=raw[:, :2].copy(), moment=raw[:, 2].copy())
        log = [{"plate": 0, "start": a, "stop": b, "side": side, "distance_m": None, "far": False}
               for a, b in contacts(raw[:, 1])]
        notes.append("leg2d raw plate channels (ForX, ForY, -MomZ) applied to the foot, as leg2d.m does")
    else:
        # plates already at the point rate are used as they are (ForcePlate.resampled interpolates even at
        # equal rates, which turns the COP sample next to a masked one into NaN)
        plates = [p if (abs(p.rate - trial.point_rate) < 1e-9 and p.force.shape[0] == n)
                  else p.resampled(trial.point_rate, n) for p in trial.force_plates]
        if not plates:
            raise InputError(path, "no force plates; expected ground reaction forces for inverse dynamics",
                             field="force_plates")
        if feet is None:
            feet = {}
            for s in legs:
                S = SIDE_LETTERS[s]
                feet[s] = np.stack([_marker(trial.markers, f"{S}{m}") for m in ("LM", "HEE", "MT5")], axis=1)
        from gaitlab.dynamics import FAR_CONTACT_M

        if rotation is None:
            lab = [(p.force, p.cop, p.free_moment) for p in plates]
        else:
            R = np.asarray(rotation, dtype=float)
            lab = [(p.force @ R.T, p.cop @ R.T, p.free_moment @ R.T) for p in plates]
        single = len(legs) == 1
        loads, log = assign_loads(lab, feet, path=path, max_distance=FAR_CONTACT_M if single else None)
        if not log:
            notes.append("no force plate is ever loaded (vertical force never above the contact threshold): "
                         "the joint moments are inertial only, not stance kinetics")
        far = [c for c in log if c["far"]]
        if far:
            what = "not applied (single-leg model: taken as the other foot's)" if single else "check the assignment"
            notes.append(f"{len(far)} plate contacts are > {FAR_CONTACT_M} m from the nearest foot; {what}")
    sides = list(loads)
    x = np.column_stack([np.column_stack([loads[s].force, loads[s].moment]) for s in sides])[frames]
    if preset.filter == "leg2d":
        y = leg2d_filter(t + trial.start_time, x, cutoff)[0]
    else:  # one call for both feet
        y = butter_lowpass(x, 1.0 / float(np.median(np.diff(t))), cutoff)
    out = {s: FootLoad(force=y[:, 3 * i: 3 * i + 2], moment=y[:, 3 * i + 2]) for i, s in enumerate(sides)}
    return out, log, notes


def events_from_contacts(log: list[dict], t: np.ndarray) -> list[Any]:
    """Foot Strike / Foot Off events at the start / end of each interior plate contact."""
    from gaitlab.trial import Event

    ev = []
    for c in log:
        if c["side"] is None:
            continue
        if c["start"] > 0:
            ev.append(Event("Foot Strike", c["side"], float(t[c["start"]]), "force plate"))
        if c["stop"] < t.size:
            ev.append(Event("Foot Off", c["side"], float(t[c["stop"] - 1]), "force plate"))
    return sorted(ev, key=lambda e: e.time)


# ============================================================================ prosthesis
def prosthesis_parameters(params: Any, side: str, extra_mass: float = PROSTHESIS_EXTRA_MASS_KG,
                          inertia: dict[str, float] | None = None) -> Any:
    """Segment parameters with one side's shank and foot replaced by the prosthesis (Robotica §6.2).

    The extra mass is shared by shank and foot in proportion to their intact masses; COM locations
    are kept; the inertias about the COM become ``inertia`` (default :data:`PROSTHESIS_INERTIA_KGM2`).
    """
    from gaitlab.model.sagittal import Segment

    inertia = dict(PROSTHESIS_INERTIA_KGM2 if inertia is None else inertia)
    sh, ft = params.segment(side, "shank"), params.segment(side, "foot")
    total = sh.mass + ft.mass
    out = params
    for name, seg in (("shank", sh), ("foot", ft)):
        m = seg.mass + extra_mass * seg.mass / total
        out = out.with_segment(side, name, Segment(mass=m, length=seg.length, com=seg.com, inertia=inertia[name]))
    return out


def phase_intervals(events: list[Any], side: str, start: str, stop: str) -> list[tuple[float, float]]:
    """[start event, next stop event) intervals of one side (e.g. Foot Off -> Foot Strike = swing)."""
    ev = sorted((e.time, e.label) for e in events if e.side == side)
    out = []
    for i, (t0, lab) in enumerate(ev):
        if lab == start:
            nxt = [tt for tt, ll in ev[i + 1:] if ll == stop]
            if nxt:
                out.append((t0, nxt[0]))
    return out


def _peak_in(t: np.ndarray, x: np.ndarray, intervals: list[tuple[float, float]]) -> float:
    """Mean over intervals of the peak |x| in each interval."""
    peaks = [np.max(np.abs(x[(t >= a) & (t <= b)])) for a, b in intervals if np.any((t >= a) & (t <= b))]
    return float(np.mean(peaks)) if peaks else float("nan")


def prosthesis_effect(intact: Any, pros: Any, side: str, events: list[Any]) -> dict[str, Any]:
    """Change of peak knee / hip moment and power, swing and stance, prosthesis vs intact (%)."""
    s = side[0]
    t0, t1 = float(intact.time[0]), float(intact.time[-1])
    swing = [(a, b) for a, b in phase_intervals(events, side, "Foot Off", "Foot Strike") if t0 <= a and b <= t1]
    stance = [(a, b) for a, b in phase_intervals(events, side, "Foot Strike", "Foot Off") if t0 <= a and b <= t1]
    out: dict[str, Any] = {"side": side, "swing_intervals": len(swing), "stance_intervals": len(stance)}
    for phase, iv in (("swing", swing), ("stance", stance)):
        for joint in ("knee", "hip"):
            for qty in ("moment", "power"):
                a = _peak_in(intact.time, getattr(intact, qty)[f"{s}_{joint}"], iv)
                b = _peak_in(pros.time, getattr(pros, qty)[f"{s}_{joint}"], iv)
                out[f"{phase}_{joint}_{qty}"] = {"intact": a, "prosthesis": b,
                                                 "change_pct": 100 * (b - a) / a if a else float("nan")}
    return out


# ============================================================================ validation
def leg2d_validation(res: Any, reference: Path) -> dict[str, Any]:
    """RMS / max difference of angles, velocities and moments against leg2d's reference results.

    Sign mapping (leg2d: hip flexion, knee flexion, ankle plantarflexion + for angles and moments):
    moment hip = -leg2d, knee = -leg2d, ankle = +leg2d; angle hip, knee = leg2d, ankle = -leg2d - π/2
    (gaitlab's ankle is 0 with the foot axis ⟂ shank; leg2d's is the raw foot-shank angle).
    """
    from gaitlab.io.tables import read_leg2d_reference

    ref = read_leg2d_reference(reference)
    if len(ref) != res.time.size:
        raise InputError(reference, f"{len(ref)} rows; expected {res.time.size} (one per input frame)")
    side = res.legs[0][0]
    out: dict[str, Any] = {"reference": str(reference)}
    sign_m = {"hip": -1.0, "knee": -1.0, "ankle": 1.0}
    for j in JOINTS:
        mom = res.moment[f"{side}_{j}"] / res.body_mass
        d = mom - sign_m[j] * ref[f"{j}_moment_Nm_kg"].to_numpy()
        ang = res.angle[f"{side}_{j}"]
        vel = res.velocity[f"{side}_{j}"]
        if j == "ankle":
            ra, rv = -ref["ankle_angle_rad"].to_numpy() - np.pi / 2, -ref["ankle_vel_rad_s"].to_numpy()
        else:
            ra, rv = ref[f"{j}_angle_rad"].to_numpy(), ref[f"{j}_vel_rad_s"].to_numpy()
        da = np.angle(np.exp(1j * (ang - ra)))
        out[j] = {"moment_rms_Nm_kg": float(np.sqrt(np.mean(d * d))), "moment_max_Nm_kg": float(np.max(np.abs(d))),
                  "angle_max_rad": float(np.max(np.abs(da))), "velocity_max_rad_s": float(np.max(np.abs(vel - rv)))}
    return out


def pig_body_mass(trial: Any) -> float | None:
    """The body mass Nexus normalised the Plug-in Gait outputs by, kg (None without them).

    Median over loaded frames (plate |F| > 300 N, PiG |GRF| > 5 N/kg) of |plate force| (N) / |PiG
    ``{S}GroundReactionForce``| (N/kg), pooled over side x plate pairs (median of the pair medians).
    """
    grf = {k: v for k, v in trial.model_outputs.items()
           if k[:1] in "LR" and "GroundReactionForce" in k and trial.model_units.get(k) == "N/kg"}
    if not grf or not trial.force_plates:
        return None
    ratios = []
    for g3 in grf.values():
        g = np.linalg.norm(np.asarray(g3, dtype=float), axis=1)
        for fp in trial.plates_at_point_rate():
            f = np.linalg.norm(fp.force, axis=1)
            with np.errstate(invalid="ignore"):
                on = (g > 5.0) & (f > 300.0)
            if on.sum() > 5:
                ratios.append(float(np.median(f[on] / g[on])))
    if not ratios:
        return None
    m = float(np.median(ratios))
    return m if 20.0 < m < 300.0 else None


def pig_validation(res: Any, trial: Any, frames: slice, loads: dict[str, Any], body_mass: float
                   ) -> dict[str, Any] | None:
    """gaitlab's sagittal moments vs the Plug-in Gait moments stored in the trial (issue 3 §6c).

    Compared in stance with measured GRF (the side's assigned load |Fz| > :data:`PIG_STANCE_FZ_N`), per-kg:
    gaitlab ``moment / body_mass`` against component 0 of ``{S}{Joint}Moment`` (N·m/kg; X is the flexion /
    extension axis, internal, extensor + — the sign read off the data in tests/test_pig_reference.py).

    Returns
    -------
    ``{"l_ankle": {"r", "rms_Nm_kg", "frames", "pig_peak_Nm_kg", "r_pig_6hz", "rms_pig_6hz_Nm_kg"}, ...}``
    (``*_pig_6hz``: against the PiG moment low-passed at 6 Hz, 2nd-order zero-lag Butterworth — separates its
    frame-to-frame noise), or None when the trial holds no PiG moments.
    """
    from gaitlab.signal import butter_lowpass

    out: dict[str, Any] = {}
    rate = float(trial.point_rate)
    for side in res.legs:
        S = SIDE_LETTERS[side]
        stance = np.abs(loads[side].force[:, 1]) > PIG_STANCE_FZ_N
        for j in JOINTS:
            key = next((k for k in trial.model_outputs if k.startswith(f"{S}{j.capitalize()}Moment")
                        and trial.model_units.get(k) == "N.m/kg"), None)
            if key is None:
                continue
            pig = np.asarray(trial.model_outputs[key], dtype=float)[frames, 0]
            ours = res.moment[f"{side[0]}_{j}"] / body_mass
            sel = stance & np.isfinite(pig) & np.isfinite(ours)
            if sel.sum() < 10:
                continue
            d = ours[sel] - pig[sel]
            fin = np.isfinite(pig)
            pig_f = np.full_like(pig, np.nan)
            if fin.sum() > 16:
                pig_f[fin] = butter_lowpass(pig[fin], rate, 6.0)
            sel_f = sel & np.isfinite(pig_f)
            df = ours[sel_f] - pig_f[sel_f]
            out[f"{side[0]}_{j}"] = {
                "pig_output": key, "frames": int(sel.sum()),
                "r": float(np.corrcoef(ours[sel], pig[sel])[0, 1]), "rms_Nm_kg": float(np.sqrt(np.mean(d * d))),
                "pig_peak_Nm_kg": float(np.max(np.abs(pig[sel]))),
                "r_pig_6hz": float(np.corrcoef(ours[sel_f], pig_f[sel_f])[0, 1]) if sel_f.sum() > 2 else None,
                "rms_pig_6hz_Nm_kg": float(np.sqrt(np.mean(df * df))) if sel_f.sum() > 2 else None}
    return out or None


def pig_checks(v: dict[str, Any]) -> list[dict[str, Any]]:
    """checks entries of :func:`pig_validation`: the ankle against issue 3 §6c, hip and knee for information."""
    checks = []
    src = "Plug-in Gait moments stored in the file (Vicon Nexus); tolerance issue 3 §6c (ankle, stance)"
    for k, m in v.items():
        side, joint = {"l": "left", "r": "right"}[k[0]], k[2:]
        ankle = joint == "ankle"
        checks.append({"name": f"Plug-in Gait {side} {joint} moment r (stance)", "measured": m["r"], "published": 1.0,
                       "unit": "", "tolerance": f">= {PIG_ANKLE_R_MIN}" if ankle else None,
                       "pass": bool(m["r"] >= PIG_ANKLE_R_MIN) if ankle else None, "source": src})
        checks.append({"name": f"Plug-in Gait {side} {joint} moment RMS (stance)", "measured": m["rms_Nm_kg"],
                       "published": 0.0, "unit": "N.m/kg", "tolerance": PIG_ANKLE_RMS_MAX_NM_KG if ankle else None,
                       "pass": bool(m["rms_Nm_kg"] <= PIG_ANKLE_RMS_MAX_NM_KG) if ankle else None, "source": src})
    return checks


def truth_validation(res: Any, truth_csv: Path) -> dict[str, Any]:
    """RMS difference of the moments against a synth ``truth.csv`` (generating moments), N·m."""
    import pandas as pd

    df = pd.read_csv(truth_csv)
    if len(df) != res.time.size:
        raise InputError(truth_csv, f"{len(df)} rows; expected {res.time.size}")
    out: dict[str, Any] = {"reference": str(truth_csv)}
    for k in res.keys():
        col = f"{k}_moment"
        if col in df:
            d = res.moment[k] - df[col].to_numpy()
            out[k] = {"moment_rms_Nm": float(np.sqrt(np.mean(d * d))), "moment_max_Nm": float(np.max(np.abs(d))),
                      "range_Nm": float(np.ptp(df[col].to_numpy()))}
    return out


# ============================================================================ figures
def _figures(res: Any, events: list[Any], outdir: Path, pros: Any | None, pside: str | None,
             loads: dict[str, Any] | None = None) -> list[dict]:
    """Moment / power figures vs % cycle; ``loads`` (side -> FootLoad) drops cycles without ground contact."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from gaitlab.dynamics import time_normalise_cycles
    from gaitlab.io.atomic import save_figure

    figs = []
    colours = {"l": "tab:red", "r": "tab:blue"}
    pct = np.linspace(0, 100, 101)

    def cycles(side: str) -> list[float]:
        return sorted(e.time for e in events if e.side == side and e.label == "Foot Strike")

    from gaitlab.dynamics import CONTACT_THRESHOLD_N

    def loaded(side: str) -> np.ndarray | None:
        """Per cycle: was this foot's whole stance on a plate (vertical GRF above the contact
        threshold from 5 % to 50 % of the cycle)?  Partly measured stances would bias the mean."""
        if not loads or side not in loads:
            return None
        fz = time_normalise_cycles(res.time, np.asarray(loads[side].force)[:, 1], cycles(side))
        return fz[:, 5:51].min(axis=1) > CONTACT_THRESHOLD_N if len(fz) else None

    for qty, unit, fname in (("moment", "N·m/kg", "moments.png"), ("power", "W/kg", "powers.png")):
        fig, axes = plt.subplots(1, 3, figsize=(12, 3.8), constrained_layout=True)
        vs_cycle = False
        for ax, j in zip(axes, JOINTS, strict=True):
            for side in res.legs:
                k = f"{side[0]}_{j}"
                y = getattr(res, qty)[k] / res.body_mass
                cyc = time_normalise_cycles(res.time, y, cycles(side))
                on_plate = loaded(side)
                n_all = len(cyc)
                if on_plate is not None and on_plate.any():
                    cyc = cyc[on_plate]  # a cycle without ground contact would average zero stance kinetics in
                if len(cyc):
                    vs_cycle = True
                    m, sd = cyc.mean(axis=0), cyc.std(axis=0)
                    n_txt = f"n={len(cyc)}" if len(cyc) == n_all else f"n={len(cyc)} of {n_all} on a plate"
                    ax.plot(pct, m, color=colours[side[0]], ls="--" if side == "left" else "-",
                            label=f"{side} ({n_txt})")
                    ax.fill_between(pct, m - sd, m + sd, color=colours[side[0]], alpha=0.2)
                else:
                    ax.plot(res.time, y, color=colours[side[0]], label=side)
            ax.axhline(0, color="0.6", lw=0.8)
            ax.set_title(j)
            ax.set_xlabel("% gait cycle (heel strike to heel strike)" if vs_cycle else "time (s)")
        sign = "extensor / plantarflexor +" if qty == "moment" else "generation +"
        axes[0].set_ylabel(f"{qty} ({unit}), {sign}")
        axes[0].legend(fontsize=8)
        save_figure(fig, outdir / fname)
        plt.close(fig)
        figs.append({"file": fname, "caption": f"Joint {qty}s ({unit}) of the sagittal 7-link ID, mean ± SD over "
                                               "cycles between heel strikes (vs time when no cycle is complete)."})
    if pros is not None:
        s = pside[0]
        fig, axes = plt.subplots(2, 2, figsize=(10, 6.5), constrained_layout=True)
        hs = cycles(pside)
        for r, qty, unit in ((0, "moment", "N·m"), (1, "power", "W")):
            for c, j in enumerate(("knee", "hip")):
                ax = axes[r, c]
                for lab, obj, col in (("intact", res, "0.3"), ("prosthesis", pros, "tab:orange")):
                    y = getattr(obj, qty)[f"{s}_{j}"]
                    cyc = time_normalise_cycles(obj.time, y, hs)
                    if len(cyc):
                        ax.plot(pct, cyc.mean(axis=0), color=col, label=lab)
                    else:
                        ax.plot(obj.time, y, color=col, label=lab)
                ax.set_title(f"{pside} {j} {qty}")
                ax.set_ylabel(f"{qty} ({unit})")
                ax.set_xlabel("% gait cycle" if len(hs) > 1 else "time (s)")
                ax.axhline(0, color="0.6", lw=0.8)
        axes[0, 0].legend(fontsize=8)
        save_figure(fig, outdir / "prosthesis.png")
        plt.close(fig)
        figs.append({"file": "prosthesis.png", "caption": f"{pside} knee and hip moment and power, intact vs "
                                                          "prosthesis inertial parameters (same kinematics and GRF)."})
    return figs


# ============================================================================ stage
def _opensim_route(outdir: Path, coordinates: Path, external_loads: Path, osim: Path, cutoff: float | None,
                   reference: Path | None) -> dict[str, Any]:
    import pandas as pd

    from gaitlab.io.atomic import write_csv, write_json

    try:
        from gaitlab.opensim_id import OPENSIM_SETUP_CUTOFF_HZ, run_opensim_id
    except ImportError as exc:
        raise InputError(coordinates, f"the OpenSim route is not available in this build ({exc})",
                         field="--coordinates") from None
    table, results = run_opensim_id(coordinates, external_loads, osim,
                                    cutoff=OPENSIM_SETUP_CUTOFF_HZ if cutoff is None else cutoff,
                                    reference_sto=reference)
    cols = ["time"] + [c for c in table.columns if c.count("_") >= 2 and c.split("_")[0] in ("l", "r")
                       and c.split("_", 2)[2] in QUANTITIES]
    joints = table[cols].copy()
    joints["time"] = joints["time"] - joints["time"].iloc[0]
    write_csv(outdir / "joints.csv", joints)
    write_csv(outdir / "events.csv", pd.DataFrame(columns=["time", "side", "label", "source"]))
    results["tables"] = results.get("tables", []) + [
        {"file": "joints.csv", "caption": "Joint angles, velocities, moments, powers (OpenSim route)."},
        {"file": "events.csv", "caption": "No events in the OpenSim route inputs."}]
    write_json(outdir / "results.json", results)
    return results


@dataclass
class Computation:
    """What the id stage computes from one trial, before tables, figures and summaries.

    ``time`` (n,) s of the analysed ``frames``; ``loads`` per foot (lab frame, N and N·m about the lab
    origin); ``contacts`` the plate contacts (indices into the analysed frames); ``result`` the
    :class:`gaitlab.dynamics.IDResult` (its ``q``, ``qd``, ``qdd`` are the model's kinematics).
    """

    model: Any
    time: np.ndarray
    frames: slice
    loads: dict
    contacts: list[dict]
    result: Any
    cutoff: float
    cutoff_source: str
    marker_set: str
    notes: list[str]


def compute(trial: Any, pre: Preset, cutoff: float | None, body_mass: float, src: str | None = None,
            preset_name: str = "gaitlab") -> Computation:
    """The stage's computation on a trial in memory: kinematics (leg2d / Winter marker route or any marker
    set :mod:`gaitlab.kinematics` knows), model, plate loads per foot, batched inverse dynamics.

    ``cutoff`` Hz, ``None`` for the preset's (or residual analysis); ``body_mass`` kg; ``src`` the input's path
    for messages.  :func:`run` and ``bench/bench_id.py`` both call this.
    """
    from gaitlab.dynamics import inverse_dynamics
    from gaitlab.model.anthropometry import segment_parameters
    from gaitlab.model.sagittal import build_model, chain_coordinates

    t_all = trial.time
    legs = tuple(legs_present(trial.markers))
    names = {k.upper() for k in trial.markers}
    leg2d_set = bool(legs) and bool({"LSHO", "RSHO"} & names)
    if not leg2d_set and pre.filter == "leg2d":
        raise InputError(src, f"preset {preset_name} needs the leg2d marker set ({{S}}SHO GTRO LEK LM HEE MT5)",
                         field="--preset")
    if leg2d_set:
        t = t_all
        frames = slice(None)
        if pre.filter == "butterworth":
            S = [SIDE_LETTERS[s] for s in legs]
            pts = {f"{s}{m}": _marker(trial.markers, f"{s}{m}")[:, [0, 2]] for s in S for m in ("GTRO", "LEK", "LM")}
            fc = float(cutoff) if cutoff is not None else (pre.cutoff or choose_cutoff(t, pts))
            cutoff_source = "given" if cutoff is not None else ("preset" if pre.cutoff else "residual analysis")
        else:
            fc = float(cutoff) if cutoff is not None else float(pre.cutoff or 6.0)
            cutoff_source = "given" if cutoff is not None else "preset"
        if not 0 < fc < trial.point_rate / 2:
            raise InputError(None, f"cutoff {fc} Hz; expected between 0 and {trial.point_rate / 2} Hz (Nyquist)",
                             field="--cutoff")
        mm = marker_model(t, trial.markers, pre, fc, src, trial.start_time)
        params = segment_parameters(float(body_mass), mm.lengths, foot_com=mm.foot_com, table=pre.table, path=src)
        model = build_model(params, legs=mm.legs, sliding=pre.sliding, com_follows_length=pre.com_follows_length)
        q, qd, qdd = chain_coordinates(model, mm.pelvis, mm.hat_axis, mm.leg_kin)
        loads, contacts, notes = foot_loads(trial, mm.legs, t, pre, fc, src)
        marker_set = "leg2d"
        notes = notes + mm.notes
    else:
        if cutoff is not None and not 0 < cutoff < trial.point_rate / 2:
            raise InputError(None, f"cutoff {cutoff} Hz; expected between 0 and {trial.point_rate / 2} Hz (Nyquist)",
                             field="--cutoff")
        model, q, qd, qdd, frames, fc, cutoff_source, feet, rot, notes, marker_set = generic_kinematics(
            trial, pre, cutoff, float(body_mass), src)
        t = t_all[frames]
        loads, contacts, lnotes = foot_loads(trial, model.legs, t, pre, fc, src, feet=feet, rotation=rot,
                                             frames=frames)
        notes = notes + lnotes
        start = frames.start or 0
        for c in contacts:  # contact indices relative to the analysed frames
            c["start"], c["stop"] = max(0, c["start"] - start), max(0, min(t.size, c["stop"] - start))
    res = inverse_dynamics(model, q, qd, qdd, loads, time=t)
    return Computation(model=model, time=t, frames=frames, loads=loads, contacts=contacts, result=res,
                       cutoff=float(fc), cutoff_source=cutoff_source, marker_set=marker_set, notes=list(notes))


def run(input: str | Path | None, outdir: str | Path, *, mass: float | None = None, cutoff: float | None = None,
        prosthesis_side: str | None = None, prosthesis_mass: float = PROSTHESIS_EXTRA_MASS_KG,
        prosthesis_inertia: tuple[float, float] | None = None, preset: str | None = None,
        format: str | None = None, coordinates: str | Path | None = None,  # noqa: A002
        external_loads: str | Path | None = None, osim: str | Path | None = None,
        reference: str | Path | None = None, figures: bool = True) -> dict[str, Any]:
    """Inverse dynamics of one recording; writes joints.csv, events.csv, results.json, figures.

    Parameters
    ----------
    input
        Recording / trial directory / leg2d text (``None`` with the OpenSim route).
    outdir
        Output directory (created).
    mass
        Body mass, kg (default: the trial's subject mass).
    cutoff
        Low-pass cutoff, Hz (default: the preset's, or residual analysis).
    prosthesis_side
        ``"left"`` / ``"right"``: also run with that shank and foot given the prosthesis parameters
        (``prosthesis_mass`` kg extra, ``prosthesis_inertia`` = (shank, foot) kg·m² about the COM).
    preset
        ``"gaitlab"`` (default), ``"leg2d"``, ``"leg2d-refresults"``.
    format
        Reader name when the extension is ambiguous (see ``gaitlab.io.read.READERS``).
    coordinates, external_loads, osim
        The OpenSim route (all three together).
    reference
        Reference results to validate against (default: ``leg2d_refresults.mat`` / ``_DERIVED.csv`` next to a
        leg2d input, ``truth.csv`` next to a synth C3D).
    figures
        Write the PNG figures.

    Returns
    -------
    The results dict (also written to ``results.json``).
    """
    import pandas as pd

    from gaitlab.dynamics import inverse_dynamics, joint_work, peak
    from gaitlab.io.atomic import write_csv, write_json
    from gaitlab.model.sagittal import build_model

    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    route = [coordinates, external_loads, osim]
    if any(x is not None for x in route):
        if not all(x is not None for x in route):
            raise InputError(None, "the OpenSim route needs --coordinates FILE.mot, --external-loads FILE.xml and "
                             "--osim FILE.osim together", field="--coordinates")
        return _opensim_route(outdir, Path(coordinates), Path(external_loads), Path(osim), cutoff,
                              None if reference is None else Path(reference))
    if input is None:
        raise InputError(None, "no input; expected a recording, a trial directory or the OpenSim route options")
    from gaitlab.io.read import read_trial

    path = Path(input)
    trial = read_trial(path, format=format)
    src = str(path)
    name = preset or "gaitlab"
    if name not in PRESETS:
        raise InputError(None, f"preset {name!r}; expected one of {sorted(PRESETS)}", field="--preset")
    pre = PRESETS[name]
    if prosthesis_side not in (None, "left", "right"):
        raise InputError(None, f"prosthesis side {prosthesis_side!r}; expected left or right",
                         field="--prosthesis-side")
    if not (np.isfinite(prosthesis_mass) and 0 <= prosthesis_mass <= 20):
        raise InputError(None, f"prosthesis mass {prosthesis_mass!r} kg; expected 0 to 20 kg",
                         field="--prosthesis-mass")
    if prosthesis_inertia is not None and not all(np.isfinite(v) and 0 <= v <= 5 for v in prosthesis_inertia):
        raise InputError(None, f"prosthesis inertia {prosthesis_inertia!r}; expected two values 0 to 5 kg·m²",
                         field="--prosthesis-inertia")
    body_mass = mass if mass is not None else trial.subject.mass
    warnings: list[str] = []
    mass_source = "given" if mass is not None else "recording"
    if body_mass is None:
        body_mass = pig_body_mass(trial)
        mass_source = "plate force / Plug-in Gait GroundReactionForce (N/kg)"
        if body_mass is not None:
            warnings.append(f"no body mass recorded: {body_mass:.1f} kg from the plate force over the Plug-in Gait "
                            "GroundReactionForce (N/kg) Nexus stored; pass --mass KG to override")
    if body_mass is None:
        raise InputError(path, "no body mass in the recording; pass --mass KG", field="mass")
    n = trial.n_frames
    if n < 16:
        raise InputError(path, f"{n} frames; expected at least 16 for filtering and differentiation", field="frames")
    comp = compute(trial, pre, cutoff, float(body_mass), src, preset_name=name)
    model, params, t, frames, loads, contacts = (comp.model, comp.model.params, comp.time, comp.frames, comp.loads,
                                                 comp.contacts)
    fc, cutoff_source, marker_set, res = comp.cutoff, comp.cutoff_source, comp.marker_set, comp.result
    warnings += comp.notes
    legs_used = model.legs
    events = list(trial.events) or events_from_contacts(contacts, t)
    events_source = "file" if trial.events else "force plate contacts"

    # ---------------------------------------------------------------- tables
    cols: dict[str, np.ndarray] = {"time": t}
    for k in res.keys():
        for qty in QUANTITIES:
            cols[f"{k}_{qty}"] = getattr(res, qty)[k]
    write_csv(outdir / "joints.csv", pd.DataFrame(cols))
    write_csv(outdir / "events.csv", pd.DataFrame([{"time": e.time, "side": e.side, "label": e.label,
                                                    "source": e.source} for e in events],
                                                  columns=["time", "side", "label", "source"]))
    # ---------------------------------------------------------------- results
    joints: dict[str, Any] = {}
    for side in legs_used:
        hs = sorted(e.time for e in events if e.side == side and e.label == "Foot Strike" and t[0] <= e.time <= t[-1])
        cycles = list(zip(hs[:-1], hs[1:], strict=True))
        for j in JOINTS:
            k = f"{side[0]}_{j}"
            pm = peak(res.moment[k])
            w = joint_work(t, res.power[k], cycles or None)
            joints[k] = {"peak_moment_Nm": pm, "peak_moment_Nm_kg": pm / body_mass, "peak_power_W": peak(res.power[k]),
                         "work_per_cycle_J": {key: float(np.mean([c[key] for c in w])) for key in
                                              ("positive", "negative", "net")},
                         "work_basis": f"{len(cycles)} cycles" if cycles else "whole record"}
            for phase, (a, b) in (("stance", ("Foot Strike", "Foot Off")), ("swing", ("Foot Off", "Foot Strike"))):
                iv = [(x, y) for x, y in phase_intervals(events, side, a, b) if t[0] <= x and y <= t[-1]]
                if iv:
                    wp = joint_work(t, res.power[k], iv)
                    joints[k][f"work_{phase}_J"] = {key: float(np.mean([c[key] for c in wp]))
                                                     for key in ("positive", "negative", "net")}
                    joints[k][f"work_{phase}_J"]["n"] = len(iv)
    residual = None
    if len(legs_used) == 2:
        r = res.base_residual
        rms = np.sqrt(np.mean(r ** 2, axis=0))
        residual = {"rms_Fx_N": float(rms[0]), "rms_Fz_N": float(rms[1]), "rms_My_Nm": float(rms[2]),
                    "rms_Fz_per_weight": float(rms[1] / (body_mass * model.gravity))}
    else:
        warnings.append("single leg: the base residual is not computed (the HAT and the other leg are unmeasured)")
    checks: list[dict[str, Any]] = []
    validation: dict[str, Any] = {}
    ref = Path(reference) if reference is not None else None
    if ref is None and trial.provenance.get("format") == "leg2d":
        for cand in ("leg2d_refresults.mat", "leg2d_refresults_DERIVED.csv"):
            if (path.parent / cand).is_file():
                ref = path.parent / cand
                break
    if ref is None:  # a synth C3D (or a trial directory ingested from one) with its truth.csv beside it
        src0 = Path(str(trial.provenance.get("source") or path))
        for cand in (path, src0):
            if cand.suffix.lower() == ".c3d" and (cand.parent / "truth.csv").is_file():
                ref = cand.parent / "truth.csv"
                break
    if ref is not None:
        if ref.name == "truth.csv":
            v = truth_validation(res, ref)
            validation["synth_truth"] = v
            for k in res.keys():
                if k in v:
                    checks.append({"name": f"synthetic truth: {k} moment RMS", "measured": v[k]["moment_rms_Nm"],
                                   "published": 0.0, "unit": "N.m", "tolerance": SYNTH_RMS_TOLERANCE_NM,
                                   "pass": bool(v[k]["moment_rms_Nm"] <= SYNTH_RMS_TOLERANCE_NM),
                                   "source": f"gaitlab.synth generating moments ({ref})"})
        else:
            v = leg2d_validation(res, ref)
            validation["leg2d"] = v
            for j in JOINTS:
                checks.append({"name": f"leg2d {j} moment RMS vs refresults ({name} preset)",
                               "measured": v[j]["moment_rms_Nm_kg"], "published": 0.0, "unit": "N.m/kg",
                               "tolerance": LEG2D_RMS_TOLERANCE,
                               "pass": bool(v[j]["moment_rms_Nm_kg"] <= LEG2D_RMS_TOLERANCE),
                               "source": "csu-hmc/GaitAnalysisToolKit leg2d refresults.mat; tolerance issue 3 §6a"})
    if ref is None and marker_set == "pig":
        pv = pig_validation(res, trial, frames, loads, float(body_mass))
        if pv:
            validation["plug_in_gait"] = pv
            checks += pig_checks(pv)
    pros = None
    effect = None
    if prosthesis_side:
        if prosthesis_side not in legs_used:
            raise InputError(path, f"prosthesis side {prosthesis_side} has no markers; legs present {legs_used}",
                             field="--prosthesis-side")
        inertia = None if prosthesis_inertia is None else {"shank": prosthesis_inertia[0],
                                                           "foot": prosthesis_inertia[1]}
        pparams = prosthesis_parameters(params, prosthesis_side, prosthesis_mass, inertia)
        pmodel = build_model(pparams, legs=legs_used, sliding=pre.sliding, com_follows_length=pre.com_follows_length)
        pros = inverse_dynamics(pmodel, res.q, res.qd, res.qdd, loads, time=t)
        effect = prosthesis_effect(res, pros, prosthesis_side, events)
        effect["extra_mass_kg"] = prosthesis_mass
        effect["inertia_kgm2"] = inertia or PROSTHESIS_INERTIA_KGM2
        for key, pub in (("swing_knee_moment", "knee_moment"), ("swing_hip_moment", "hip_moment"),
                         ("swing_knee_power", "power"), ("swing_hip_power", "power")):
            meas = effect[key]["change_pct"]
            checks.append({"name": f"prosthesis: {key.replace('_', ' ')} peak change", "measured": meas,
                           "published": ROBOTICA_SWING_CHANGE_PCT[pub], "unit": "%", "tolerance": 10.0,
                           "pass": bool(np.isfinite(meas) and abs(meas - ROBOTICA_SWING_CHANGE_PCT[pub]) <= 10.0),
                           "source": "Robotica 2023 §6.3, Fig. 30-31 (Winter's data; here this trial's)"})
        if not effect["swing_intervals"]:
            warnings.append("no complete swing (Foot Off -> Foot Strike) of the prosthesis side: no swing change")
    figs = _figures(res, events, outdir, pros, prosthesis_side, loads) if figures else []
    results = {
        "route": "markers",
        "marker_set": marker_set,
        "input": src,
        "mass": float(body_mass),
        "mass_source": mass_source,
        "frames": int(n),
        "rate_hz": float(trial.point_rate),
        "legs": list(legs_used),
        "preset": pre.to_dict(),
        "cutoff_hz": fc,
        "cutoff_source": cutoff_source,
        "segments": params.to_dict(),
        "model": {"coordinates": list(model.coordinate_names), "sliding": list(model.sliding),
                  "com_follows_length": model.com_follows_length},
        "events_source": events_source,
        "contacts": contacts,
        "joints": joints,
        "residual": residual,
        "validation": validation,
        "prosthesis": effect,
        "checks": checks,
        "warnings": warnings,
        "figures": figs,
        "tables": [{"file": "joints.csv", "caption": "Joint angles (rad), velocities (rad/s), internal moments "
                                                     "(N·m, extensor +) and powers (W) per side."},
                   {"file": "events.csv", "caption": f"Gait events ({events_source})."}],
    }
    write_json(outdir / "results.json", results)
    return results
