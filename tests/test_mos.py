"""Margins of stability: analytic cases, walking direction, real-data checks, stage / CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest

from gaitlab.errors import InputError
from gaitlab.gravity import GRAVITY as G
from gaitlab.stability.mos import (
    margins_of_stability,
    pendulum_length,
    step_margins,
    summarise,
    xcom,
)

RATE = 100.0


def constant_velocity_case(v: float = 1.2, u: float = 0.05, n: int = 600, y_mt5: float = 0.12,
                           x_toe: float = 4.0, height: float = 0.9, direction: float = 1.0):
    """CoM at constant velocity (dir*v, u, 0) over a fixed left foot; heel strikes every second."""
    t = np.arange(n) / RATE
    com = np.c_[direction * v * t, 0.01 + u * t, np.full(n, height)]
    heel = np.tile([direction * 0.5, 0.1, 0.0], (n, 1))
    toe = np.tile([direction * x_toe, 0.1, 0.0], (n, 1))
    mt5 = np.tile([direction * 0.7, y_mt5, 0.0], (n, 1))
    hs = np.arange(0, n, 100)
    return t, com, heel, toe, mt5, hs


def test_xcom_definition():
    """XcoM = p + v / sqrt(g / l) (Hof 2005 eq. 3 as in the paper)."""
    p = np.array([[0.0, 0.1, 0.9]])
    v = np.array([[1.0, -0.2, 0.0]])
    w0 = np.sqrt(G / 0.81)
    np.testing.assert_allclose(xcom(p, v, 0.81), p + v / w0, rtol=0, atol=1e-15)
    with pytest.raises(InputError):
        xcom(p, v, 0.0)


def test_pendulum_length_known():
    """Heel 0.9 m below and 0.3 m behind the CoM at every heel strike: l = sqrt(0.9² + 0.3²)."""
    com = np.tile([0.3, 0.0, 0.9], (50, 1))
    heel = np.zeros((50, 3))
    assert pendulum_length(heel, com, np.array([0, 10, 20])) == pytest.approx(np.hypot(0.9, 0.3), rel=1e-14)


def test_step_margins_exact_unfiltered():
    """Analytic: constant CoM velocity, fixed BoS — min ML margin at the last frame, max AP at the first.

    MoS_ML = y_MT5 - (y(t_end) + u/w0); MoS_AP = x_toe - (v t_start + v/w0); exact to 1e-12 m.
    """
    v, u, l = 1.2, 0.05, 0.9
    t, com, heel, toe, mt5, hs = constant_velocity_case(v, u)
    vel = np.tile([v, u, 0.0], (t.size, 1))
    w0 = np.sqrt(G / l)
    steps = step_margins(xcom(com, vel, l), vel, mt5, toe, hs, "left")
    assert steps.ml.size == hs.size - 1
    end = hs[1:] - 1
    np.testing.assert_allclose(steps.ml, 0.12 - (0.01 + u * t[end] + u / w0), atol=1e-12)
    np.testing.assert_allclose(steps.ap, 4.0 - (v * t[hs[:-1]] + v / w0), atol=1e-12)
    assert np.all(steps.direction == 1)


def test_margins_filtered_constant_velocity():
    """Same case through the 4th-order 5 Hz Butterworth and numerical velocity: linear signals pass unchanged.

    Tolerance 1e-6 m (filter edge transients on a ramp; the pendulum length is computed from the data:
    |heel - CoM| at heel strike).
    """
    v, u = 1.2, 0.05
    t, com, heel, toe, mt5, hs = constant_velocity_case(v, u)
    steps, l = margins_of_stability(com, heel, toe, mt5, RATE, hs, "left")
    l_exp = np.mean(np.linalg.norm(heel[hs] - com[hs], axis=1))
    assert l == pytest.approx(l_exp, abs=1e-6)
    w0 = np.sqrt(G / l)
    end = hs[1:] - 1
    np.testing.assert_allclose(steps.ml, 0.12 - (0.01 + u * t[end] + u / w0), atol=1e-6)
    np.testing.assert_allclose(steps.ap, 4.0 - (v * t[hs[:-1]] + v / w0), atol=1e-6)


def test_walking_in_minus_x_mirrors():
    """Walking in -X with the scene mirrored about the Y-Z plane gives the same margins (direction -1)."""
    def mos(case):
        _, com, heel, toe, mt5, hs = case
        return margins_of_stability(com, heel, toe, mt5, RATE, hs, "left")[0]

    a = mos(constant_velocity_case())
    b = mos(constant_velocity_case(direction=-1.0))
    # for -X walking 'left' is -Y: mirror the ML geometry too
    t, com, heel, toe, mt5, hs = constant_velocity_case(direction=-1.0)
    com[:, 1] *= -1
    mt5[:, 1] *= -1
    heel[:, 1] *= -1
    c = margins_of_stability(com, heel, toe, mt5, RATE, hs, "left")[0]
    np.testing.assert_allclose(c.ml, a.ml, atol=1e-9)
    np.testing.assert_allclose(b.ap, a.ap, atol=1e-9)
    assert np.all(b.direction == -1)


def test_right_side_sign():
    """Right foot: lateral is -Y; a right MT5 at y = -0.12 with the CoM at +0.01 + u t is mirrored correctly."""
    v, u = 1.2, 0.0
    t, com, heel, toe, mt5, hs = constant_velocity_case(v, u)
    mt5[:, 1] = -0.12
    steps, l = margins_of_stability(com, heel, toe, mt5, RATE, hs, "right")
    np.testing.assert_allclose(steps.ml, 0.12 + 0.01, atol=1e-6)


def test_missing_markers_and_few_heel_strikes():
    t, com, heel, toe, mt5, hs = constant_velocity_case()
    bad = mt5.copy()
    bad[50] = np.nan
    with pytest.raises(InputError, match="mt5"):
        margins_of_stability(com, heel, toe, bad, RATE, hs, "left")
    with pytest.raises(InputError, match="heel strikes"):
        margins_of_stability(com, heel, toe, mt5, RATE, hs[:1], "left")
    with pytest.raises(InputError, match="side"):
        step_margins(com, com, mt5, toe, hs, "middle")


def test_summarise():
    assert summarise(np.array([0.1, 0.3, np.nan])) == {"mean": pytest.approx(0.2), "sd": pytest.approx(np.sqrt(0.02)),
                                                       "n": 2}
    assert summarise(np.array([np.nan]))["n"] == 0


def test_qualisys_real_walk(shared, tmp_path):
    """Reference data: kineticstoolkit Qualisys.c3d (200 Hz, L/R_IAS/IPS pelvis, FCC heel, FM5, FM1 as toe).

    Cross-check: l equals the mean |heel - CoM| at heel strike computed here from the filtered markers
    (1e-12 m). Plausibility: l within 0.1 m of the paper's 0.91 m (different subject), MoS_ML within
    0-20 cm for each side (one step each in this 1.7 s trial).
    """
    from gaitlab.io.read import read_trial
    from gaitlab.stability.mos import lowpass
    from gaitlab.stability.signals import com_from_pelvis
    from gaitlab.stages.stability import run

    path = shared("kineticstoolkit", "Qualisys.c3d")
    res = run(path, tmp_path, analysis="mos")
    trial = read_trial(path)
    com = lowpass(com_from_pelvis(trial.markers), trial.point_rate)
    for side, heel_name in (("left", "L_FCC"), ("right", "R_FCC")):
        hs = np.round(np.array([e.time for e in trial.events if e.side == side and e.label == "Foot Strike"])
                      * trial.point_rate).astype(int)
        heel = lowpass(trial.markers[heel_name], trial.point_rate)
        assert res["mos"][side]["l_m"] == pytest.approx(np.mean(np.linalg.norm(heel[hs] - com[hs], axis=1)),
                                                        abs=1e-12)
        assert abs(res["mos"][side]["l_m"] - 0.91) < 0.1
        assert 0.0 < res["mos"][side]["ml"]["mean"] < 0.2
        assert res["mos"][side]["ml"]["n"] == 1
    assert any("FM1" in w for w in res["warnings"])
    assert (tmp_path / "mos_steps.png").stat().st_size > 0
    saved = json.loads((tmp_path / "results.json").read_text())
    assert saved["mos"]["left"]["ml"]["n"] == 1


def test_gaitmap_mocap_has_no_pelvis(shared, tmp_path):
    """gaitmap mocap has only foot markers: the stage says so (InputError naming the file and the markers)."""
    from gaitlab.stages.stability import run

    path = shared("gaitmap", "mocap_sample.csv")
    with pytest.raises(InputError) as exc:
        run(path, tmp_path, analysis="mos")
    assert "mocap_sample.csv" in exc.value.one_line() and "pelvis" in exc.value.one_line()


def test_stage_mos_synthetic_trial_with_events_file(tmp_path):
    """A trial directory + an events CSV (time, side, label): per side keys and n = number of steps."""
    from gaitlab.stages.stability import run
    from gaitlab.trial import Trial

    t, com, heel, toe, mt5, hs = constant_velocity_case(n=800)
    markers = {"LASI": com + [0.1, 0.12, 0], "RASI": com + [0.1, -0.12, 0], "LPSI": com + [-0.1, 0.12, 0],
               "RPSI": com + [-0.1, -0.12, 0], "LHEE": heel, "LTOE": toe, "LMT5": mt5}
    Trial(point_rate=RATE, markers=markers).save(tmp_path / "trial")
    ev = tmp_path / "events.csv"
    ev.write_text("time,side,label\n" + "".join(f"{h / RATE},left,Foot Strike\n" for h in hs))
    res = run(tmp_path / "trial", tmp_path / "out", analysis="mos", events=ev)
    assert set(res["mos"]) == {"left"}
    assert res["mos"]["left"]["ml"]["n"] == hs.size - 1
    assert set(res["mos"]["left"]) >= {"ml", "ap", "l_m"}
    assert any("right" in w for w in res["warnings"])
    bad = tmp_path / "bad_events.csv"
    bad.write_text("when,side\n1,left\n")
    with pytest.raises(InputError, match="time"):
        run(tmp_path / "trial", tmp_path / "out2", analysis="mos", events=bad)


def test_synthetic_sagittal_walker_exact_ml_margin():
    """gaitlab.synth.walk is sagittal: pelvis and MT5 keep constant Y, so MoS_ML = |y_MT5 - y_CoM| exactly
    (1e-9 m) for every step, and l = mean |heel - CoM| at heel strike of the filtered markers."""
    from gaitlab.stability.mos import lowpass
    from gaitlab.stability.signals import com_from_pelvis
    from gaitlab.synth import walk

    trial = walk(12, 0.02, seed=3).to_trial()
    com = com_from_pelvis(trial.markers)
    for side, pre in (("left", "L"), ("right", "R")):
        hs = np.round(np.array([e.time for e in trial.events if e.side == side and e.label == "Foot Strike"])
                      * trial.point_rate).astype(int)
        steps, l = margins_of_stability(com, trial.markers[f"{pre}HEE"], trial.markers[f"{pre}TOE"],
                                        trial.markers[f"{pre}MT5"], trial.point_rate, hs, side)
        expected = abs(trial.markers[f"{pre}MT5"][0, 1] - com[0, 1])
        np.testing.assert_allclose(steps.ml, expected, atol=1e-9)
        assert steps.ml.size == hs.size - 1
        r = trial.point_rate
        d = np.linalg.norm(lowpass(trial.markers[f"{pre}HEE"], r)[hs] - lowpass(com, r)[hs], axis=1)
        assert l == pytest.approx(np.mean(d), abs=1e-12)


def test_stage_mos_detects_heel_strikes_without_events(tmp_path):
    """A trial without events: heel strikes come from gaitlab.events.zeni_events (warning recorded); on the
    synthetic walker they are within 0.1 s of the generator's own Foot Strike events (Zeni's heel-forward
    maximum precedes contact: 50 ms measured here)."""
    from gaitlab.stages.stability import run
    from gaitlab.synth import walk

    trial = walk(8, 0.0).to_trial()
    truth = np.array([e.time for e in trial.events if e.side == "left" and e.label == "Foot Strike"])
    trial.with_(events=[]).save(tmp_path / "noev")
    res = run(tmp_path / "noev", tmp_path / "out", analysis="mos", side="left")
    assert any("Zeni" in w for w in res["warnings"])
    import pandas as pd

    steps = pd.read_csv(tmp_path / "out" / "mos_steps.csv")
    detected = steps["t_start_s"].to_numpy()
    assert detected.size >= truth.size - 2
    assert np.all(np.min(np.abs(detected[:, None] - truth[None, :]), axis=1) <= 0.1)


def test_com_with_a_sacral_marker_instead_of_both_psis():
    """Plug-in Gait SACR (the PSIS midpoint) stands for LPSI + RPSI: same CoM when SACR is their midpoint; without
    PSIS and sacrum the error names both options."""
    import numpy as np

    from gaitlab.errors import InputError
    from gaitlab.stability.signals import com_from_pelvis

    rng = np.random.default_rng(0)
    m = {k: rng.standard_normal((5, 3)) for k in ("LASI", "RASI", "LPSI", "RPSI")}
    full = com_from_pelvis(m)
    sac = {"LASI": m["LASI"], "RASI": m["RASI"], "SACR": (m["LPSI"] + m["RPSI"]) / 2}
    np.testing.assert_allclose(com_from_pelvis(sac), full, atol=1e-15)
    with pytest.raises(InputError, match="sacral marker"):
        com_from_pelvis({"LASI": m["LASI"], "RASI": m["RASI"]})


def test_heading_deviation():
    """Angle of the step's mean horizontal CoM velocity from ±X: atan(0.5) = 26.57°; walking in -X is 0°; a
    treadmill (mean speed < 0.3 m/s) has no heading (NaN)."""
    import numpy as np

    from gaitlab.stability.mos import heading_deviation

    assert heading_deviation(np.tile([1.0, 0.5, 0.0], (10, 1))) == pytest.approx(26.565, abs=1e-3)
    assert heading_deviation(np.tile([-1.2, 0.0, 0.1], (10, 1))) == 0.0
    assert np.isnan(heading_deviation(np.tile([0.05, 0.01, 0.0], (10, 1))))


def test_mos_on_corpus_plug_in_gait_without_mt5(shared, tmp_path):
    """Real record (corpus btkdata PiG_Motion-FlatFoot-One: Plug-in Gait, no 5th-metatarsal marker): the lateral BoS
    falls back to the lateral malleolus (LANK / RANK) with a warning; MoS_ML is positive (measured 6.2 / 2.9 cm)."""
    from gaitlab.stages.stability import run

    res = run(shared("corpus", "btkdata__PiG_Motion-FlatFoot-One.c3d"), tmp_path, analysis="mos", figures=False)
    assert res["mos"]["left"]["markers"]["mt5"] == "LANK" and res["mos"]["right"]["markers"]["mt5"] == "RANK"
    assert any("lateral BoS = LANK" in w for w in res["warnings"])
    assert 0 < res["mos"]["left"]["ml"]["mean"] < 0.15 and 0 < res["mos"]["right"]["ml"]["mean"] < 0.15


def test_side_margins_skips_a_side_without_markers_or_heel_strikes():
    """side_margins (moved from the stage): a side without a heel marker, or with < 2 heel strikes, is skipped with
    the warning the stage printed before; a fallback toe marker is named."""
    from gaitlab.stability.mos import side_margins

    n = 200
    com = np.zeros((n, 3))
    foot = {"LTOE": np.ones((n, 3)), "LMT5": np.ones((n, 3))}
    r = side_margins(foot, com, 100.0, np.array([0.5, 1.5]), "left", 6.0, 4)
    assert r.summary is None and r.check is None and r.warnings == ["left: no heel marker; side skipped"]
    foot = {"LHEE": np.ones((n, 3)), "L_FM1": np.ones((n, 3)), "LMT5": np.ones((n, 3))}
    r = side_margins(foot, com, 100.0, np.array([0.5]), "left", 6.0, 4)
    assert r.summary is None and r.warnings == ["left: no toe marker; anterior BoS = L_FM1",
                                                "left: 1 heel strikes; at least 2 needed, side skipped"]
