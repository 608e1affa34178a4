"""gaitlab.kinematics: the pelvis-frame position, chord geometry and functional (SCoRE) hip centre — known answers."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gaitlab.errors import InputError
from gaitlab.kinematics import (
    ANKLE_ABADD_SIGN,
    chord_geometry,
    chord_joint_centre,
    hjc_functional,
    hjc_harrington,
    pelvis_frame,
    point_in_pelvis,
    rotate_about,
)


def _pelvis(n: int = 50, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """ASIS / mid-PSIS markers (m) of a pelvis moving and turning, and its rotations (n, 3, 3)."""
    rng = np.random.default_rng(seed)
    rot = Rotation.from_rotvec(rng.normal(scale=0.3, size=(n, 3))).as_matrix()
    pos = rng.normal(scale=0.5, size=(n, 3))
    local = {"la": [0.0, 0.12, 0.0], "ra": [0.0, -0.12, 0.0], "mp": [-0.16, 0.0, 0.02]}
    pts = {k: pos + rot @ np.array(v) for k, v in local.items()}
    return pts["la"], pts["ra"], pts["mp"], rot


def test_point_in_pelvis_recovers_the_local_point():
    """A point fixed at (anterior 0.03, left -0.08, up -0.09) m from the mid-ASIS: recovered to 1e-12 m; the
    Harrington centres come out at the regression's offsets (PW 0.24 m: up -0.30 * 240 - 10.9 mm)."""
    la, ra, mp, _ = _pelvis()
    o, ex, ey, ez = pelvis_frame(la, ra, mp)
    p = o + 0.03 * ex - 0.08 * ey - 0.09 * ez
    assert np.allclose(point_in_pelvis(la, ra, mp, p), [0.03, -0.08, -0.09], atol=1e-12)
    h = point_in_pelvis(la, ra, mp, hjc_harrington(la, ra, mp)["left"])
    assert np.allclose(h[:, 2], (-0.30 * 240 - 10.9) * 1e-3, atol=1e-9)
    assert np.allclose(h[:, 1], (0.33 * 240 + 7.3) * 1e-3, atol=1e-9)


def test_chord_geometry_of_the_chord_function():
    """The chord function's centre is at the offset from the lateral marker with a right angle at it."""
    rng = np.random.default_rng(2)
    a = rng.normal(size=(20, 3)) * 0.01 + [0.0, 0.0, 0.5]
    c = rng.normal(size=(20, 3)) * 0.01 + [0.0, -0.05, 0.05]
    b = c + [0.05, 0.0, 0.15]
    j = chord_joint_centre(a, b, c, 0.043, 0.1)
    d, ang = chord_geometry(a, c, j)
    assert np.allclose(d, 0.043, atol=1e-12) and np.allclose(ang, np.pi / 2, atol=1e-9)


def test_functional_centre_recovers_a_ball_joint():
    """A thigh turning about a point fixed in the pelvis (pelvis-local (-0.05, 0.08, -0.08) m, thigh-local
    (0.01, 0.02, 0.25) m) by 3-D rotations: SCoRE recovers both to 1e-9 m (a frame with a NaN is left out); a
    stretch of fewer than MIN_FUNCTIONAL_FRAMES (10) frames is refused (the one SCoRE, calibration.score_centre;
    before review 2 #5 this copy accepted 2)."""
    la, ra, mp, _ = _pelvis(80)

    o, ex, ey, ez = pelvis_frame(la, ra, mp)
    rp = np.stack([ex, ey, ez], axis=2)
    rng = np.random.default_rng(5)
    rt = Rotation.from_rotvec(rng.normal(scale=0.4, size=(80, 3))).as_matrix()
    cp, ct = np.array([-0.05, 0.08, -0.08]), np.array([0.01, 0.02, 0.25])
    t_o = o + rp @ cp - rt @ ct
    t_o[7] = np.nan
    got_p, got_t, sv = hjc_functional(rp, o, rt, t_o)
    assert np.allclose(got_p, cp, atol=1e-9) and np.allclose(got_t, ct, atol=1e-9)
    assert sv.shape == (6,) and sv[-1] > 0
    with pytest.raises(InputError, match="expected at least 10"):
        hjc_functional(rp[:9], o[:9], rt[:9], t_o[:9])


def test_rotate_about_known_answer():
    """(1, 0, 0) about the z axis through the origin by 90 deg -> (0, 1, 0); a point on the axis stays."""
    pts = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 2.0]])
    out = rotate_about(pts, np.zeros((2, 3)), np.array([[0.0, 0.0, 3.0]] * 2), np.pi / 2)
    assert np.allclose(out, [[0.0, 1.0, 0.0], [0.0, 0.0, 2.0]], atol=1e-15)


def test_cgm24_ankle_centre_from_chord_and_ankle_abadd(shared):
    """Reference data (corpus/pyc3dserver__pyCGM2_lower_limb_CGM24_Walking01.c3d, pyCGM2 CGM 2.4), through the
    route (review 2 #13): ``sagittal_kinematics(**plug_in_gait_options(...))`` on the file's markers, PROCESSING
    measurements and virtual points.  Its ankle centres (chord from gaitlab's own Davis hip and chord knee, the
    file's AnkleWidth, ShankRotation, marker diameter, rotated by the file's AnkleAbAdd with ANKLE_ABADD_SIGN) sit
    on the file's LTIO / RTIO within 0.2 mm (median; measured 2026-12-17: 0.11 / 0.08 mm; knee centres 0.29 /
    0.25 mm from LFEO / RFEO); without the rotation 6.7 / 9.9 mm; with the opposite signs more than 1 mm."""
    from gaitlab.io.read import read_trial
    from gaitlab.kinematics import legs_with_markers, plug_in_gait_options, sagittal_kinematics

    trial = read_trial(shared("corpus", "pyc3dserver__pyCGM2_lower_limb_CGM24_Walking01.c3d"))
    virtual = {k: v for k, v in trial.model_outputs.items() if trial.model_units.get(k) == "m"}
    opts, notes = plug_in_gait_options(trial.markers, trial.subject.measurements, virtual,
                                       legs_with_markers(trial.markers, "pig"))
    assert opts["ankle_abadd"] == {s: ANKLE_ABADD_SIGN[s] * trial.subject.measurements[f"ankle_abadd_{s}"]
                                   for s in ("left", "right")}
    assert any("the file's {S}AnkleAbAdd left +8.9°, right -13.2° applied as rotations left -8.9°, right -13.2°"
               in n for n in notes)

    def ankle_error(**o):
        kin = sagittal_kinematics(trial.markers, trial.point_rate, progression="none", **o)
        return [float(np.nanmedian(np.linalg.norm(kin.joint_centres_3d[f"{S.lower()}_ankle"] - virtual[f"{S}TIO"],
                                                  axis=1))) for S in "LR"]

    assert max(ankle_error(**opts)) < 2e-4
    assert min(ankle_error(**{k: v for k, v in opts.items() if k != "ankle_abadd"})) > 6e-3
    flipped = {s: -v for s, v in opts["ankle_abadd"].items()}
    assert min(ankle_error(**(opts | {"ankle_abadd": flipped}))) > 1e-3


_PELVIS = {"LASI": [0.1, 0.12, 1.0], "RASI": [0.1, -0.12, 1.0], "LPSI": [-0.05, 0.05, 1.0], "RPSI": [-0.05, -0.05, 1.0]}


@pytest.mark.parametrize("value, widths, match", [
    ({"left": 8.9}, True, "expected .v. <= 1.5708 rad"),
    ({"left": "8.9deg"}, True, "expected a number"),
    ({"middle": 0.1}, True, "side 'middle'"),
    ({"left": 0.1}, False, "without joint_widths"),
    ({"left": float("nan")}, True, "expected .v. <="),
])
def test_ankle_abadd_is_checked(value, widths, match):
    """Review 2 #10: sagittal_kinematics(ankle_abadd=) refuses degrees (8.9 -> 8.9 rad), non-numbers, unknown sides
    and a rotation without joint_widths (before: turned by 8.9 rad, a bare ValueError, or ignored silently)."""
    from gaitlab.kinematics import sagittal_kinematics

    m = {k: np.tile(p, (20, 1)) for k, p in _PELVIS.items()}
    jw = {"knee": {"left": 0.1}, "ankle": {"left": 0.07}} if widths else None
    with pytest.raises(InputError, match=match) as exc:
        sagittal_kinematics(m, 100.0, marker_set="pig", joint_widths=jw, ankle_abadd=value, path="t.c3d")
    assert exc.value.field == "ankle_abadd"
