"""gaitlab.calibration (CAST landmarks, technical frames) and gaitlab.io.reltech (UWA static calibration)."""

from __future__ import annotations

import numpy as np
import pytest

from gaitlab import calibration as cal
from gaitlab.io import reltech


def _rotations(n, seed=0):
    """n random proper rotations (3, 3) and translations (3,)."""
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    R = np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
                  np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
                  np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1)], 1)
    return R, rng.normal(scale=0.5, size=(n, 3))


def _move(R, t, pts):
    """pts (k, 3) moved by each (R, t): (n, k, 3)."""
    return np.einsum("nij,kj->nki", R, pts) + t[:, None, :]


def test_segment_frame_plug_in_gait_pelvis():
    """Known answer: Plug-in Gait's pelvis [PELO, LASI - RASI, PELO - SACR, yzx] on a subject facing +X, Z up is
    x forward, y left, z up (origin the mid-ASIS)."""
    lasi, rasi, sacr = np.array([[0.1, 0.12, 1.0]]), np.array([[0.1, -0.12, 1.0]]), np.array([[-0.08, 0.0, 1.02]])
    pelo = 0.5 * (lasi + rasi)
    o, axes = cal.segment_frame(pelo, lasi - rasi, pelo - sacr, "yzx")
    np.testing.assert_allclose(o, pelo)
    np.testing.assert_allclose(axes[0, :, 1], [0, 1, 0], atol=1e-12)
    assert axes[0, 0, 0] > 0.99 and axes[0, 2, 2] > 0.99
    np.testing.assert_allclose(axes[0].T @ axes[0], np.eye(3), atol=1e-12)
    assert np.linalg.det(axes[0]) == pytest.approx(1.0)
    # the UWA pelvis [PELO, RASI - LASI, SACR - PELO, zyx] on the same markers: z right, y up, x forward
    _, uwa = cal.segment_frame(pelo, rasi - lasi, sacr - pelo, "zyx")
    np.testing.assert_allclose(uwa[0, :, 2], [0, -1, 0], atol=1e-12)
    assert uwa[0, 2, 1] > 0.99 and uwa[0, 0, 0] > 0.99
    with pytest.raises(ValueError):
        cal.segment_frame(pelo, lasi, rasi, "xxz")


def test_uwa_triad_frame_known_answer():
    """Markers 1-3 at (0, 1, 0), (1, 0, 0), (0, -1, 0): origin their centroid (1/3, 0, 0); y = M1 - M3 direction
    (+Y); z parallel to (M2 - O) × (M1 - M3) = (2/3, 0, 0) × (0, 2, 0) = +Z; x = y × z = +X."""
    m1, m2, m3 = (np.array([v], dtype=float) for v in ([0, 1, 0], [1, 0, 0], [0, -1, 0]))
    o, axes = cal.uwa_triad_frame(m1, m2, m3)
    np.testing.assert_allclose(o, [[1 / 3, 0, 0]])
    np.testing.assert_allclose(axes[0], np.eye(3), atol=1e-12)


def test_local_global_round_trip_and_moving_frame():
    """A point fixed in a triad follows it exactly when the triad moves rigidly (known transforms)."""
    R, t = _rotations(20)
    triad = np.array([[0.0, 0.1, 0.0], [0.05, 0.0, 0.01], [0.0, -0.1, 0.0]])
    pts = _move(R, t, triad)
    o, axes = cal.uwa_triad_frame(pts[:, 0], pts[:, 1], pts[:, 2])
    o0, axes0 = cal.uwa_triad_frame(*(triad[i][None] for i in range(3)))
    landmark = np.array([0.03, -0.2, 0.05])
    local = cal.to_local(o0, axes0, landmark[None])[0]
    np.testing.assert_allclose(cal.to_global(o, axes, local), np.einsum("nij,j->ni", R, landmark) + t, atol=1e-12)
    np.testing.assert_allclose(cal.to_local(o, axes, cal.to_global(o, axes, np.tile(local, (20, 1)))),
                               np.tile(local, (20, 1)), atol=1e-12)


def test_rigid_fit_recovers_known_transform_with_a_marker_missing():
    """Söderkvist-Wedin on a 4-marker cluster moved by known (R, t): exact, also with one marker missing in some
    frames; NaN with only two markers seen."""
    R, t = _rotations(30, seed=1)
    ref = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.08, 0.0], [0.02, 0.03, 0.06]])
    pts = _move(R, t, ref)
    pts[5:10, 2] = np.nan
    pts[12, :2] = np.nan
    Rf, tf = cal.rigid_fit(ref, pts)
    ok = np.ones(30, bool)
    ok[12] = False
    np.testing.assert_allclose(Rf[ok], R[ok], atol=1e-12)
    np.testing.assert_allclose(tf[ok], t[ok], atol=1e-12)
    assert np.isnan(Rf[12]).all() and np.isnan(tf[12]).all()


def test_cast_calibrate_then_reconstruct_exactly():
    """CAST: a landmark seen with the cluster in frames 0-7 only is rebuilt in every frame exactly (rigid cluster
    moved by known transforms)."""
    R, t = _rotations(40, seed=2)
    ref = np.array([[0.0, 0.0, 0.0], [0.12, 0.01, 0.0], [0.01, 0.09, 0.02]])
    landmark = np.array([0.05, -0.3, 0.04])
    cluster = _move(R, t, ref)
    truth = np.einsum("nij,j->ni", R, landmark) + t
    seen = truth.copy()
    seen[8:] = np.nan
    ref_out, local, rms, n = cal.calibrate_landmark(cluster, seen)
    assert n == 8 and rms < 1e-12
    np.testing.assert_allclose(cal.reconstruct_landmark(cluster, ref_out, local), truth, atol=1e-12)
    with pytest.raises(ValueError):
        cal.calibrate_landmark(cluster, np.full((40, 3), np.nan))
    with pytest.raises(ValueError):
        cal.reference_configuration(np.full((3, 3, 3), np.nan))


def test_project_on_line():
    """The foot of the perpendicular from (1, 2, 3) to the x axis is (1, 0, 0)."""
    np.testing.assert_allclose(cal.project_on_line(np.array([[1.0, 2, 3]]), np.array([[5.0, 0, 0]]),
                                                   np.array([[7.0, 0, 0]])), [[1, 0, 0]])


def _uwa_trial(n=25, helical=1.0):
    """Synthetic UWA trial: left thigh / shank triads moved by known transforms; the landmarks' triad-frame
    coordinates (mm) as the model writes them into PROCESSING.  Written with :func:`cal.uwa_triad_frame` itself,
    so the round trip checks the plumbing (units, stems, helical axis), not the frame rule: that is
    :func:`test_uwa_frame_rules_on_fast_walking`."""
    R, t = _rotations(n, seed=3)
    thigh = np.array([[0.0, 0.1, 0.05], [0.04, 0.0, 0.06], [0.0, -0.1, 0.05]])
    shank = thigh + [0.0, 0.0, -0.4]
    o0, a0 = cal.uwa_triad_frame(*(thigh[i][None] for i in range(3)))
    s0, b0 = cal.uwa_triad_frame(*(shank[i][None] for i in range(3)))
    world = {"LFC": np.array([0.0, 0.05, -0.2]), "MFC": np.array([0.0, -0.05, -0.2]),
             "KHA1": np.array([0.01, 0.1, -0.21]), "KHA2": np.array([0.01, -0.1, -0.21]),
             "LMAL": np.array([0.0, 0.035, -0.6]), "MMAL": np.array([0.01, -0.035, -0.6])}
    proc: dict[str, object] = {"HelicalKnee": [helical]}
    for name, p in world.items():
        o, a = (s0, b0) if "MAL" in name else (o0, a0)
        local = cal.to_local(o, a, p[None])[0] * 1000.0
        stem = {"LFC": "LLFCpointerRelTech", "MFC": "LMFCpointerRelTech", "KHA1": "LKHA1", "KHA2": "LKHA2",
                "LMAL": "LLMALAnatRelTech", "MMAL": "LMMALAnatRelTech"}[name]
        for axis, v in zip("XYZ", local, strict=True):
            proc[stem + axis] = [float(v)]
    markers = {}
    for i in range(3):
        markers[f"LTH{i + 1}"] = np.einsum("nij,j->ni", R, thigh[i]) + t
        markers[f"LTB{i + 1}"] = np.einsum("nij,j->ni", R, shank[i]) + t
    truth = {k: np.einsum("nij,j->ni", R, v) + t for k, v in world.items()}
    return {"PROCESSING": proc}, markers, truth


def test_uwa_landmarks_rebuilt_from_processing():
    """Known answer: the landmarks written in the triad frames (mm) come back at their true lab positions (m) in
    every frame; the knee centre is the condyle midpoint projected on the helical axis (HelicalKnee = 1), or the
    midpoint itself (HelicalKnee = 0); a note says so."""
    params, markers, truth = _uwa_trial()
    notes: list[str] = []
    out = reltech.uwa_landmarks(params, markers, 1e-3, notes)
    assert sorted(out) == ["LKJC_cast", "LLFC_cast", "LLMAL_cast", "LMFC_cast", "LMMAL_cast"]
    for k in ("LFC", "MFC", "LMAL", "MMAL"):
        np.testing.assert_allclose(out[f"L{k}_cast"], truth[k], atol=1e-12)
    mid = 0.5 * (truth["LFC"] + truth["MFC"])
    want = cal.project_on_line(mid, truth["KHA1"], truth["KHA2"])
    np.testing.assert_allclose(out["LKJC_cast"], want, atol=1e-12)
    # the midpoint (0, 0, -0.2) is 14.1 mm from the axis (x = 0.01, z = -0.21), so the projection moves it
    assert np.linalg.norm(out["LKJC_cast"] - mid, axis=1) == pytest.approx(np.full(25, np.hypot(0.01, 0.01)))
    assert "helical knee axis" in notes[0]
    params0, markers0, _ = _uwa_trial(helical=0.0)
    np.testing.assert_allclose(reltech.uwa_landmarks(params0, markers0, 1e-3)["LKJC_cast"], mid, atol=1e-12)


def test_uwa_landmarks_absent_without_parameters_or_triad():
    params, markers, _ = _uwa_trial()
    assert reltech.uwa_landmarks({}, markers, 1e-3) == {}
    del markers["LTB2"]  # no shank triad: no malleoli, so nothing for the leg
    assert reltech.uwa_landmarks(params, markers, 1e-3) == {}


def test_uwa_landmarks_on_the_motonms_trial(shared):
    """motonms__Fast_Walking.c3d (UWA model, Nexus 1.5): the reader rebuilds both legs' condyles, malleoli and knee
    centres; the condyles keep the digitised knee width (|LFC - MFC| of the parameters: 97.6 / 106.1 mm) in every
    frame the triad is seen, and the knee centre sits between the condyles' ends (within half the knee width of
    their midpoint).  Plumbing and units only: two points fixed in one orthonormal frame keep their distance under
    any rule; the rule is checked by :func:`test_uwa_frame_rules_on_fast_walking`."""
    from gaitlab.io.read import read_trial

    trial = read_trial(shared("corpus", "motonms__Fast_Walking.c3d"))
    m = trial.markers
    for s, width in (("L", 97.6), ("R", 106.1)):
        d = np.linalg.norm(m[f"{s}LFC_cast"] - m[f"{s}MFC_cast"], axis=1) * 1000.0
        seen = np.isfinite(d)
        assert seen.sum() > 300
        np.testing.assert_allclose(d[seen], width, atol=0.06)
        mid = 0.5 * (m[f"{s}LFC_cast"] + m[f"{s}MFC_cast"])
        assert np.nanmax(np.linalg.norm(m[f"{s}KJC_cast"] - mid, axis=1)) * 1000.0 < width / 2
    assert any("UWA static calibration" in n for n in trial.provenance["notes"])


def test_cast_rebuilds_the_labs_condyles_and_malleoli(shared):
    """Real-data check, opensim__walking5.c3d (thigh / shank triads TH1-3 / TB1-3, condyles and malleoli seen in
    450 of 1103 frames): calibrated on the first fifth of the frames that show them, the landmarks rebuilt from
    the triads in the other 360 frames stay close to the measured ones.  Measured 2026-12-17: condyles median
    1.9-2.2 mm, 95th percentile 3.1-3.5 mm; malleoli median 0.25-1.1 mm, 95th 1.0-1.6 mm (the cluster's
    soft-tissue motion relative to the bone landmarks); bars: condyles median <= 2.5, p95 <= 4 mm; malleoli
    median <= 1.5, p95 <= 2 mm."""
    from gaitlab.io.read import read_trial

    m = read_trial(shared("corpus", "opensim__walking5.c3d")).markers
    for s in "LR":
        for lm, triad, med_bar, p95_bar in (("LFC", "TH", 2.5, 4.0), ("MFC", "TH", 2.5, 4.0),
                                            ("LMAL", "TB", 1.5, 2.0), ("MMAL", "TB", 1.5, 2.0)):
            cluster = np.stack([m[f"{s}{triad}{i}"] for i in (1, 2, 3)], axis=1)
            landmark = m[f"{s}{lm}"]
            idx = np.flatnonzero(np.isfinite(landmark[:, 0]) & np.isfinite(cluster).all(axis=(1, 2)))
            calib, rest = idx[: idx.size // 5], idx[idx.size // 5:]
            seen = landmark.copy()
            seen[rest] = np.nan
            ref, local, _, n = cal.calibrate_landmark(cluster, seen, cal.reference_configuration(cluster[calib]))
            err = np.linalg.norm(cal.reconstruct_landmark(cluster, ref, local)[rest] - landmark[rest], axis=1) * 1e3
            assert n == calib.size and rest.size > 300
            assert np.median(err) <= med_bar and np.percentile(err, 95) <= p95_bar, (s, lm, np.median(err))


def test_functional_centre_of_a_known_hinge():
    """SCoRE / SARA known answer: two clusters turning about a hinge (axis y through (0.1, *, 0.4)) by 0-60°,
    the whole leg moving rigidly: the centre found lies on the axis (its x, z exact), the two estimates agree."""
    n = 50
    flex = np.deg2rad(np.linspace(0.0, 60.0, n))
    hinge = np.array([0.1, 0.0, 0.4])
    thigh = hinge + np.array([[0.02, 0.05, 0.15], [-0.03, 0.06, 0.2], [0.0, 0.07, 0.1]])
    shank = hinge + np.array([[0.02, 0.05, -0.15], [-0.03, 0.06, -0.2], [0.01, 0.04, -0.1]])
    c, s_ = np.cos(flex), np.sin(flex)
    Ry = np.zeros((n, 3, 3))
    Ry[:, 0, 0], Ry[:, 0, 2], Ry[:, 1, 1], Ry[:, 2, 0], Ry[:, 2, 2] = c, s_, 1.0, -s_, c
    R1, _ = _rotations(1, seed=4)
    R = np.repeat(R1, n, axis=0)  # one overall orientation, a moving origin
    t = np.linspace([0.0, 0.0, 0.0], [1.2, 0.1, 0.05], n)
    shank_local = hinge + np.einsum("nij,kj->nki", Ry, shank - hinge)
    th = _move(R, t, thigh)
    sh = np.einsum("nij,nkj->nki", R, shank_local) + t[:, None, :]
    centre, _, _, rms = cal.functional_centre(th[0], th, sh[0], sh)
    assert rms < 1e-9
    local = np.einsum("nji,nj->ni", R, centre - t)  # back in the leg's own frame
    np.testing.assert_allclose(local[:, [0, 2]], np.tile(hinge[[0, 2]], (n, 1)), atol=1e-9)
    np.testing.assert_allclose(local[:, 1], local[0, 1], atol=1e-9)
    with pytest.raises(ValueError):
        cal.functional_centre(th[0], th[:5], sh[0], sh[:5])


def test_uwa_optimal_hip_in_the_pelvis_frame():
    """Known answer: a level pelvis facing +X (Y left, Z up), mid-ASIS (0.1, 0, 1.0); the UWA pelvis frame is x
    forward, y up, z right, so LOptimalHip = (-40, -105, -92) mm lies at (0.06, 0.092, 0.895) m.  With only SACR
    (no PSIS pair) the same; without OptimalHip = 1, nothing."""
    n = 4
    m = {"LASI": [0.1, 0.12, 1.0], "RASI": [0.1, -0.12, 1.0], "LPSI": [-0.08, 0.05, 1.0], "RPSI": [-0.08, -0.05, 1.0]}
    markers = {k: np.tile(v, (n, 1)) for k, v in m.items()}
    proc = {"OptimalHip": [1.0], "LOptimalHipX": [-40.0], "LOptimalHipY": [-105.0], "LOptimalHipZ": [-92.0]}
    np.testing.assert_allclose(reltech.optimal_hip(proc, markers, "L", 1e-3), np.tile([0.06, 0.092, 0.895], (n, 1)),
                               atol=1e-12)
    sacr = {"LASI": markers["LASI"], "RASI": markers["RASI"], "SACR": np.tile([-0.08, 0.0, 1.0], (n, 1))}
    np.testing.assert_allclose(reltech.optimal_hip(proc, sacr, "L", 1e-3)[0], [0.06, 0.092, 0.895], atol=1e-12)
    assert reltech.optimal_hip({**proc, "OptimalHip": [0.0]}, markers, "L", 1e-3) is None
    assert reltech.optimal_hip(proc, markers, "R", 1e-3) is None


def _triad_rules():
    """Every three-marker frame rule of the kind UWALBStatic.mod uses: origin the triad's centroid O, the 6 axis
    orders x the two (a, b) assignments of (M1 - M3, M2 - O) -> ``fr(m1, m2, m3) -> (origin, axes)``."""
    import itertools

    def rule(order, swap):
        def fr(m1, m2, m3):
            o = (m1 + m2 + m3) / 3.0
            a, b = (m2 - o, m1 - m3) if swap else (m1 - m3, m2 - o)
            return cal.segment_frame(o, a, b, order)
        return fr
    return {("".join(o), s): rule("".join(o), s) for o in itertools.permutations("xyz") for s in (False, True)}


def test_uwa_frame_rules_on_fast_walking(shared):
    """Reference test (review 2 #4), motonms__Fast_Walking.c3d (UWA model, Nexus 1.5): the frame rule must be the
    model's, not any rule.  The malleoli (shank triad TB1-3) must keep a steady distance to the foot markers CAL /
    MT1 / MT5, and the thigh-stored hip centre (``Thigh{S}HJCRelTech``, thigh triad TH1-3) to the pelvis markers
    LASI / RASI / SACR.  Score: the median of those 9 distance SDs per side.  Measured 2026-12-17 over the 12
    rules of :func:`_triad_rules`: UWA's (``yzx``, a = M1 - M3) 3.25 / 4.16 mm (L / R); the next best is
    4.57 (yxz) / 4.67 mm (zxy, swapped); ``xyz`` 5.82 / 10.2 mm.  Bars: the UWA rule is the smallest, at most
    5 mm, and every other rule is at least 10 % larger.  :func:`gaitlab.calibration.uwa_triad_frame` must be that
    rule.  The pelvis rule of :func:`gaitlab.io.reltech.optimal_hip` (``zyx``, a = RASI - LASI, b = SACR - PELO):
    the pelvis-stored hip (``{S}OptimalHip``) is 11.3 / 13.4 mm (median) from the thigh-stored one under it, and
    >= 83.5 mm under any of the other 11 pelvis rules; bar 15 mm, and every other rule >= 50 mm."""
    import itertools

    from gaitlab.io.c3d import read_raw
    from gaitlab.io.read import read_trial

    path = shared("corpus", "motonms__Fast_Walking.c3d")
    proc = read_raw(path)["parameters"]["PROCESSING"]
    m = read_trial(path).markers  # lab frame; distances do not depend on it

    def local(stem):
        return np.array([float(np.ravel(proc[stem + ax])[0]) for ax in "XYZ"]) * 1e-3  # mm -> m

    rules = _triad_rules()
    for s in "LR":
        score = {}
        for key, fr in rules.items():
            sds = []
            for stem, triad, targets in ((f"{s}LMALAnatRelTech", "TB", (f"{s}CAL", f"{s}MT1", f"{s}MT5")),
                                         (f"{s}MMALAnatRelTech", "TB", (f"{s}CAL", f"{s}MT1", f"{s}MT5")),
                                         (f"Thigh{s}HJCRelTech", "TH", ("LASI", "RASI", "SACR"))):
                p = cal.to_global(*fr(*(m[f"{s}{triad}{i}"] for i in (1, 2, 3))), local(stem))
                sds += [np.nanstd(np.linalg.norm(p - m[t], axis=1)) * 1e3 for t in targets]
            score[key] = float(np.median(sds))
        uwa = score[("yzx", False)]
        others = [v for k, v in score.items() if k != ("yzx", False)]
        assert uwa <= 5.0 and min(others) >= 1.1 * uwa, (s, sorted(score.items(), key=lambda kv: kv[1])[:3])
        tri = [m[f"{s}TH{i}"] for i in (1, 2, 3)]
        for got, want in zip(cal.uwa_triad_frame(*tri), rules[("yzx", False)](*tri), strict=True):
            np.testing.assert_allclose(got, want, atol=1e-12, equal_nan=True)
        # the pelvis rule: the pelvis-stored and the thigh-stored hip centre agree only under the model's rule
        thigh_hip = cal.to_global(*cal.uwa_triad_frame(*tri), local(f"Thigh{s}HJCRelTech"))
        la, ra, sacr = m["LASI"], m["RASI"], 0.5 * (m["LPSI"] + m["RPSI"])
        pelo = 0.5 * (la + ra)
        dist = {}
        for order in itertools.permutations("xyz"):
            for swap in (False, True):
                a, b = (sacr - pelo, ra - la) if swap else (ra - la, sacr - pelo)
                hip = cal.to_global(*cal.segment_frame(pelo, a, b, "".join(order)), local(f"{s}OptimalHip"))
                dist["".join(order), swap] = float(np.nanmedian(np.linalg.norm(hip - thigh_hip, axis=1))) * 1e3
        model = reltech.optimal_hip(proc, m, s, 1e-3)
        assert model is not None
        d_model = float(np.nanmedian(np.linalg.norm(model - thigh_hip, axis=1))) * 1e3
        assert d_model == pytest.approx(dist["zyx", False], abs=1e-9)
        assert d_model <= 15.0 and min(v for k, v in dist.items() if k != ("zyx", False)) >= 50.0, (s, dist)


@pytest.mark.parametrize("key, value, field", [
    ("LLFCpointerRelTechY", ["abc"], "PROCESSING:LLFCpointerRelTechY"),
    ("LLMALAnatRelTechZ", [], "PROCESSING:LLMALAnatRelTechZ"),
    ("LMMALAnatRelTechX", [float("nan")], "PROCESSING:LMMALAnatRelTechX"),
    ("HelicalKnee", ["yes"], "PROCESSING:HelicalKnee"),
])
def test_uwa_malformed_parameter_names_the_field(key, value, field):
    """Review 2 #18: a calibration value the file has but cannot be read (not a number, empty, NaN) is an
    InputError naming the file and PROCESSING:<name>, not a landmark silently dropped (before: the leg's
    landmarks vanished and the trial failed later with a generic marker-set error)."""
    from gaitlab.errors import InputError

    params, markers, _ = _uwa_trial()
    params["PROCESSING"][key] = value
    with pytest.raises(InputError, match="expected a number") as exc:
        reltech.uwa_landmarks(params, markers, 1e-3, path="trial.c3d")
    assert exc.value.field == field and "trial.c3d" in str(exc.value)


def test_uwa_incomplete_xyz_and_one_sided_set():
    """Review 2 #18: an X / Y / Z triple with a member missing names the stem; a side with a condyle but no medial
    condyle in PROCESSING is skipped with a note saying what it lacks (before: skipped without a word)."""
    from gaitlab.errors import InputError

    params, markers, _ = _uwa_trial()
    del params["PROCESSING"]["LKHA1Z"]
    with pytest.raises(InputError, match="has only LKHA1X, LKHA1Y; expected X, Y and Z") as exc:
        reltech.uwa_landmarks(params, markers, 1e-3, path="trial.c3d")
    assert exc.value.field == "PROCESSING:LKHA1"
    params, markers, _ = _uwa_trial()
    for axis in "XYZ":
        del params["PROCESSING"]["LMFCpointerRelTech" + axis]
    notes: list[str] = []
    assert reltech.uwa_landmarks(params, markers, 1e-3, notes) == {}
    assert notes == ["L UWA static calibration incomplete, the leg's condyles / malleoli not rebuilt: MFC "
                     "(LMFCpointerRelTech / LMFCAnatRelTech X/Y/Z not in PROCESSING)"]


def test_rigid_fit_refuses_nearly_collinear_markers():
    """Review 2 #16: three markers 0.5 mm off a 200 mm line fix no rotation about it: NaN (below
    MIN_CLUSTER_CONDITIONING), where before a rotation was returned without a word; a 20 mm triangle is fitted."""
    ref = np.array([[0.0, 0.0, 0.0], [0.1, 0.0005, 0.0], [0.2, 0.0, 0.0]])
    R, t = cal.rigid_fit(ref, ref[None] + 0.01)
    assert np.isnan(R).all() and np.isnan(t).all()
    ref[1, 1] = 0.02
    R, t = cal.rigid_fit(ref, ref[None] + 0.01)
    np.testing.assert_allclose(R[0], np.eye(3), atol=1e-12)
    np.testing.assert_allclose(t[0], 0.01, atol=1e-12)


def test_score_is_one_implementation():
    """Review 2 #5: kinematics.hjc_functional is calibration.score_centre (no hinge) on the same frames."""
    from gaitlab.kinematics import hjc_functional

    R1, t1 = _rotations(30, seed=1)
    R2, _ = _rotations(30, seed=2)
    c1, c2 = np.array([0.01, -0.02, 0.03]), np.array([0.0, 0.05, -0.2])
    t2 = t1 + np.einsum("nij,j->ni", R1, c1) - np.einsum("nij,j->ni", R2, c2)
    a = cal.score_centre(R1, t1, R2, t2)
    b = hjc_functional(R1, t1, R2, t2)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    np.testing.assert_allclose(a[0], c1, atol=1e-12)
    np.testing.assert_allclose(a[1], c2, atol=1e-12)
