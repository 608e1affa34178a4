"""Plug-in Gait validation (issue 3 §6c): gaitlab's sagittal moments vs the PiG moments in the files.

Pipeline under test: ``gaitlab.io.read.read_trial`` (markers, force plates at the point rate) ->
markers gap-filled (≤ 10 frames) and low-passed at 6 Hz (2nd-order Butterworth, zero lag) ->
``gaitlab.kinematics.sagittal_kinematics`` (Plug-in Gait marker set, pelvis pitch, knee and ankle
centres by the PiG chord function) -> Winter segment table scaled to the trial
(``gaitlab.model.anthropometry``) -> 7-link model with sliding knee / ankle joints
(``gaitlab.model.sagittal``) -> ``gaitlab.dynamics.inverse_dynamics`` with each plate contact
assigned to the foot whose markers are nearest its COP (``gaitlab.dynamics.assign_loads``).

PiG's sign convention, checked on the data (correlation of each component of ``*Moment`` with
gaitlab's internal extensor-positive moments, both files, all joints): component 0 (X, the
flexion / extension axis) with sign +1 — PiG's X moment is internal, hip / knee extension and
ankle plantarflexion positive, already divided by body mass (N·m/kg after gaitlab's reader).

Comparison window: frames where the side's foot is loaded on a plate (|Fz| > 20 N) — stance with
measured GRF; elsewhere PiG has no force to work with either.
"""

from __future__ import annotations

import numpy as np
import pytest

from gaitlab.kinematics import (
    PIG_DAVIS_BETA_RAD,
    PIG_DAVIS_THETA_RAD,
    apply_rotation,
    sagittal_kinematics,
    used_markers,
    valid_window,
)

#: Acceptance at the ankle in stance (issue 3 §6c).
ANKLE_R_MIN = 0.95
ANKLE_RMS_MAX = 0.15  # N·m/kg
#: Winter (2009) Fig. 4.1 / Table 4.1: greater trochanter to glenohumeral joint = 0.818 H - 0.530 H.
HAT_LENGTH_PER_HEIGHT = 0.818 - 0.530
#: Plug-in Gait default marker diameter, m.
MARKER_DIAMETER = 0.014


def _virtual(c3d, trial, name):
    labels = c3d["parameters"]["POINT"]["LABELS"]["value"]
    v = (c3d["data"]["points"][:3, labels.index(name), :].T * 1e-3) @ np.asarray(trial.lab_rotation).T
    v[np.all(v == 0, axis=1)] = np.nan
    return v


def pig_id(path, *, centres: str) -> dict:
    """Run the pipeline on one PiG file; return per-side/joint metrics and a few facts.

    ``centres``: 'processing' (Davis HJC + chord with the file's PROCESSING widths),
    'recovered' (Harrington HJC + chord offsets recovered from the file's PiG virtual points
    KNE->?FEO, ANK->?TIO: width / 2 + marker radius), 'markers' (Harrington HJC, KNE / ANK).
    """
    import ezc3d

    from gaitlab.dynamics import assign_loads, inverse_dynamics
    from gaitlab.io.read import read_trial
    from gaitlab.model.anthropometry import segment_parameters
    from gaitlab.model.sagittal import build_model
    from gaitlab.signal import butter_lowpass, derivative, fill_gaps

    trial = read_trial(path)
    c3d = ezc3d.c3d(str(path))
    rate = trial.point_rate
    need = used_markers(trial.markers, "pig", chord=centres != "markers")
    a, b = valid_window(trial.markers, need, max_gap=10)  # the window where every marker used is seen
    markers = {n: butter_lowpass(fill_gaps(trial.markers[n][a:b], 10, n)[0], rate, 6.0) for n in need}

    options: dict = {"pitch_from": "pelvis"}
    if centres == "processing":
        P = {k: float(np.ravel(v["value"])[0]) for k, v in c3d["parameters"]["PROCESSING"].items()
             if not k.startswith("__")}
        options |= {"hjc": "davis",
                    "hjc_params": {"leg_length": {"left": P["LLegLength"] / 1e3, "right": P["RLegLength"] / 1e3},
                                   "asis_trochanter": {"left": P["LAsisTrocanterDistance"] / 1e3,
                                                       "right": P["RAsisTrocanterDistance"] / 1e3},
                                   "inter_asis": P["InterAsisDistance"] / 1e3,
                                   "theta": PIG_DAVIS_THETA_RAD, "beta": PIG_DAVIS_BETA_RAD},
                    "joint_widths": {"knee": {"left": P["LKneeWidth"] / 1e3, "right": P["RKneeWidth"] / 1e3},
                                     "ankle": {"left": P["LAnkleWidth"] / 1e3, "right": P["RAnkleWidth"] / 1e3}}}
    elif centres == "recovered":
        def width(S, marker, virtual):
            d = np.linalg.norm(trial.markers[S + marker] - _virtual(c3d, trial, S + virtual), axis=1)
            return 2.0 * (float(np.nanmedian(d)) - MARKER_DIAMETER / 2)

        options["joint_widths"] = {"knee": {"left": width("L", "KNE", "FEO"), "right": width("R", "KNE", "FEO")},
                                   "ankle": {"left": width("L", "ANK", "TIO"), "right": width("R", "ANK", "TIO")}}
    kin = sagittal_kinematics(markers, rate, marker_diameter=MARKER_DIAMETER, path=path, **options)

    plates = [tuple(apply_rotation(x, kin.rotation)[a:b] for x in (fp.force, fp.cop, fp.free_moment))
              for fp in trial.plates_at_point_rate()]
    mass = trial.subject.mass
    mass_source = "PROCESSING:Bodymass"
    if mass is None:
        # the mass Nexus normalised by: |plate force| / |PiG GroundReactionForce (N/kg)| while loaded
        ratios = []
        for S in "LR":
            g = np.linalg.norm(trial.model_outputs[S + "GroundReactionForce"][a:b], axis=1)
            for force, _, _ in plates:
                f = np.linalg.norm(force, axis=1)
                on = (g > 5.0) & (f > 300.0)
                if on.sum() > 5:
                    ratios.append(float(np.median(f[on] / g[on])))
        mass = float(np.median(ratios))
        mass_source = "plate force / PiG GroundReactionForce"
    loads, log = assign_loads(plates, kin.foot_markers)
    if "hat" in kin.segment_lengths:  # C7 present: hip centre to C7
        hat = kin.segment_lengths["hat"]
    else:  # lower-body set: Winter's proportion of the recorded height (leg moments do not depend on it)
        hat = HAT_LENGTH_PER_HEIGHT * trial.subject.height
    params = segment_parameters(mass, kin.model_lengths(hat_length=hat), foot_com=kin.foot_com())
    model = build_model(params, legs=kin.legs, sliding=("knee", "ankle"))
    q = kin.to_q(model)
    res = inverse_dynamics(model, q, derivative(q, rate), derivative(q, rate, 2), loads, time=kin.time)
    out = {"mass": mass, "mass_source": mass_source, "window": (a, b), "contacts": log, "metrics": {}}
    for side in kin.legs:
        S = side[0].upper()
        stance = np.abs(loads[side].force[:, 1]) > 20.0
        for joint in ("hip", "knee", "ankle"):
            key = next(k for k in trial.model_outputs if k.startswith(f"{S}{joint.capitalize()}Moment"))
            pig3 = trial.model_outputs[key][a:b]
            pig = pig3[:, 0]
            ours = res.moment[f"{side[0]}_{joint}"] / mass
            sel = stance & np.isfinite(pig) & np.isfinite(ours)
            rs = [float(np.corrcoef(ours[sel], pig3[sel, c])[0, 1]) for c in range(3)]
            best = int(np.argmax(np.abs(rs)))
            d = ours[sel] - pig[sel]
            # PiG's output low-passed like our markers (6 Hz): separates its frame-to-frame noise
            fin = np.isfinite(pig)
            pig_f = np.full_like(pig, np.nan)
            pig_f[fin] = butter_lowpass(pig[fin], rate, 6.0)
            df = ours[sel] - pig_f[sel]
            out["metrics"][f"{side[0]}_{joint}"] = {
                "r": float(np.corrcoef(ours[sel], pig[sel])[0, 1]), "rms": float(np.sqrt(np.mean(d * d))),
                "r_pig_6hz": float(np.corrcoef(ours[sel], pig_f[sel])[0, 1]),
                "rms_pig_6hz": float(np.sqrt(np.mean(df * df))),
                "frames": int(sel.sum()), "pig_peak": float(np.max(np.abs(pig[sel]))),
                "best_component": best, "best_sign": int(np.sign(rs[best]))}
    return out


def _report(record_property, name, out):
    for k, m in out["metrics"].items():
        record_property(f"{name}:{k}", f"r={m['r']:.3f} rms={m['rms']:.3f} N.m/kg (vs PiG at 6 Hz: "
                        f"r={m['r_pig_6hz']:.3f} rms={m['rms_pig_6hz']:.3f}) n={m['frames']}")
    print(name, {k: (round(m["r"], 3), round(m["rms"], 3), round(m["r_pig_6hz"], 3), round(m["rms_pig_6hz"], 3))
                 for k, m in out["metrics"].items()})


def test_pig_motion3_ankle(shared, record_property):
    """PiG_Motion3_FF.c3d (Nexus, 74 kg, 3 plates).  Tolerance: ankle in stance r ≥ 0.95 and RMS ≤ 0.15
    N·m/kg (issue 3 §6c) on both sides; reference: the file's own ``LAnkleMoment`` / ``RAnkleMoment``.
    Measured: ankle r 0.999 / 0.999, RMS 0.036 / 0.034 N·m/kg (l / r); knee r 0.97 / 0.98, RMS 0.14 /
    0.10; hip r 0.98 / 0.97, RMS 0.10 / 0.11 (3-D PiG moments about the segment axes vs a sagittal
    model)."""
    out = pig_id(shared("btkdata", "PiG/PiG_Motion3_FF.c3d"), centres="processing")
    _report(record_property, "PiG_Motion3_FF", out)
    assert out["mass"] == 74.0
    assert [c["side"] for c in out["contacts"]] == ["left", "right", "left"]
    for side in "lr":
        m = out["metrics"][f"{side}_ankle"]
        assert m["frames"] > 50
        assert m["r"] >= ANKLE_R_MIN and m["rms"] <= ANKLE_RMS_MAX, m
    for k, m in out["metrics"].items():  # the other joints are reported; a gross error still fails
        assert m["r"] > 0.9, (k, m)
        # PiG's sign convention read off the data: X component, same sign as gaitlab's extensor +
        assert (m["best_component"], m["best_sign"]) == (0, 1), (k, m)


def test_pluginc3d_ankle(shared, record_property):
    """c3d.org sample09 PlugInC3D.c3d (2 plates, no PROCESSING section: no body mass, no joint widths).
    Body mass from the file: plate force / PiG GroundReactionForce (N/kg) = 66.4 kg.  Knee / ankle
    offsets (width / 2 + marker radius) recovered from the file's PiG virtual points (KNE->FEO,
    ANK->TIO distances, constant to 0.04 mm): the subject measurements PiG used, not its results.
    Tolerance: ankle in stance r ≥ 0.95 and RMS ≤ 0.15 N·m/kg (issue 3 §6c).  Measured: ankle r
    0.997 / 0.997, RMS 0.070 / 0.086 (l / r); right knee r 0.995 RMS 0.07, right hip r 0.98 RMS 0.13;
    left knee / hip r 0.50 / 0.65, RMS 0.20 / 0.50: the file's PiG left hip / knee moments carry
    frame-to-frame spikes (0.51 / 0.18 N·m/kg RMS above 6 Hz in stance); against PiG low-passed at
    6 Hz they agree at r 0.93 / 0.99, RMS 0.09 / 0.07 (asserted r > 0.9)."""
    out = pig_id(shared("btkdata", "c3d.org/sample09/PlugInC3D.c3d"), centres="recovered")
    _report(record_property, "PlugInC3D", out)
    assert out["mass"] == pytest.approx(66.4, abs=0.5)
    for side in "lr":
        m = out["metrics"][f"{side}_ankle"]
        assert m["frames"] > 30
        assert m["r"] >= ANKLE_R_MIN and m["rms"] <= ANKLE_RMS_MAX, m
    for k in ("l_hip", "l_knee"):
        assert out["metrics"][k]["r_pig_6hz"] > 0.9, out["metrics"][k]


@pytest.mark.xfail(strict=True, raises=AssertionError, reason=(
    "Markers-only joint centres (KNE / ANK markers, Harrington HJC) on PlugInC3D.c3d: the file has no "
    "knee / ankle widths, and the ANK marker lies 19-22 mm posterior of PiG's ankle centre (TIO) in the "
    "sagittal plane, i.e. ~0.15 N·m/kg of GRF lever at the ankle.  Measured: ankle stance r 0.966 / 0.988, "
    "RMS 0.190 / 0.169 N·m/kg (l / r).  With the chord-function centres it passes (test_pluginc3d_ankle)."))
def test_pluginc3d_ankle_markers_only(shared, record_property):
    out = pig_id(shared("btkdata", "c3d.org/sample09/PlugInC3D.c3d"), centres="markers")
    _report(record_property, "PlugInC3D markers-only", out)
    for side in "lr":
        m = out["metrics"][f"{side}_ankle"]
        assert m["r"] >= ANKLE_R_MIN and m["rms"] <= ANKLE_RMS_MAX, m
