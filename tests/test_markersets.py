"""gaitlab.markersets: set tables, detection from labels, canonical Plug-in Gait labels, marker maps."""

from __future__ import annotations

import numpy as np
import pytest

from gaitlab import markersets as ms
from gaitlab.errors import InputError
from gaitlab.io.marker_map import read_marker_map

IOR = ["LASIS", "RASIS", "LPSIS", "RPSIS", "LLE", "LME", "LLM", "LMM", "LCA", "LIMH", "LVMH",
       "RLE", "RLM", "RMM", "RCA", "RVMH", "C7", "LGT", "LHF"]


def _markers(names, n=5, seed=0):
    rng = np.random.default_rng(seed)
    return {k: rng.normal(size=(n, 3)) for k in names}


def test_detect_ior_labels_per_role():
    """MOtoNMS-style IOR labels: both legs; knee = LLE + LME where both exist, the lateral one alone on the
    right (no RME); toe = mean of the first and fifth metatarsal heads, or the fifth alone."""
    det = ms.detect(IOR)
    assert det.name == "ior" and det.legs == ("left", "right")
    assert det.used["left knee"] == ("LLE", "LME") and det.used["right knee"] == ("RLE",)
    assert det.used["left toe"] == ("LIMH", "LVMH") and det.used["right toe"] == ("RVMH",)
    assert det.used["left psis"] == ("LPSIS",) and det.used["trunk"] == ("C7",)
    assert "ior" in det.note() and "left knee = LLE + LME" in det.note()


def test_detect_is_case_insensitive_and_keeps_file_spelling():
    det = ms.detect(["l_asis", "R_ASIS", "Sacrum", "l_knjntln", "l_ankle", "l_heel", "l_toe"])
    assert det.name == "helen-hayes-lower" and det.legs == ("left",)
    assert det.used["sacrum"] == ("Sacrum",) and det.used["right asis"] == ("R_ASIS",)
    assert "right knee" not in det.used


def test_unknown_set_lists_missing_roles_and_labels():
    """Thigh / shank clusters only (no epicondyle or malleolus markers): the error names the closest set (the
    Qualisys hybrid set), the roles it still needs with the labels it would accept or, for the knee / ankle of a
    cluster-only set, the static calibration they need (roles that need the same, once), and the file's labels."""
    names = ["L_ASIS", "R_ASIS", "SACRUM", "L_THIGH_1", "L_SHANK_1", "L_HEEL", "L_MT_1", "R_HEEL"]
    with pytest.raises(InputError) as e:
        ms.detect(names, path="t.c3d")
    msg = e.value.one_line()
    assert "closest 'cluster-hybrid' still needs left knee, right knee (the femoral epicondyle markers of a " \
           "static calibration trial" in msg
    assert "left ankle, right ankle (the malleolus markers" in msg and "left toe (L_MT_1 + L_MT_5)" in msg
    assert msg.count("femoral epicondyle") == 1
    assert "L_THIGH_1" in msg and "--marker-map" in msg and msg.startswith("t.c3d: markers:")
    assert "\n" not in msg


def test_canonical_markers_means_and_medial():
    """Roles become Plug-in Gait labels: the lateral / medial knee pair -> LKNE / LKNE_2 (the route averages
    them), toe pair -> their mean in LTOE, PSIS per side, trunk C7; positions copied, not modified."""
    m = _markers(IOR)
    out, det = ms.canonical_markers(m, "ior")
    assert np.array_equal(out["LKNE"], m["LLE"]) and np.array_equal(out["LKNE_2"], m["LME"])
    assert "RKNE_2" not in out and np.array_equal(out["RKNE"], m["RLE"])
    assert np.allclose(out["LTOE"], 0.5 * (m["LIMH"] + m["LVMH"]))
    assert np.array_equal(out["LPSI"], m["LPSIS"]) and np.array_equal(out["C7"], m["C7"])
    assert set(out) == {"LASI", "RASI", "LPSI", "RPSI", "LKNE", "LKNE_2", "LANK", "LANK_2", "RKNE", "RANK",
                        "RANK_2", "LHEE", "RHEE", "LTOE", "RTOE", "C7"}
    assert np.array_equal(m["LLE"], _markers(IOR)["LLE"])


def test_one_psis_without_sacrum_is_missing():
    with pytest.raises(InputError, match="psis \\(both\\) or sacrum"):
        ms.detect(["L.ASIS", "R.ASIS", "L.PSIS", "L.Knee", "L.Ankle", "L.Heel", "L.Toe"], [ms.SETS["codamotion"]])


MAP = """
name = "uwa"
[sides]
left = "L"
right = "R"
[roles]
asis = "{s}ASIS"
sacrum = "L5"
knee_lateral = "{s}LE"
knee_medial = "{s}ME"
ankle_lateral = "{s}LM"
heel = "{s}CA"
toe = ["{s}IMH", "{s}VMH"]
[hip]
regression = "davis"
leg_length = {left = 0.91, right = 0.92}
"""


def test_read_marker_map_and_use_it(tmp_path):
    """A marker map names the roles; with it active, detection uses only it (also on a file another set
    would match)."""
    p = tmp_path / "map.toml"
    p.write_text(MAP)
    mm = read_marker_map(p)
    assert mm.name == "uwa" and mm.hip_regression == "davis" and mm.leg_length == {"left": 0.91, "right": 0.92}
    assert mm.roles["knee"] == (("{s}LE", "{s}ME"), ("{s}LE",), ("{s}ME",))
    assert mm.roles["toe"] == (("{s}IMH", "{s}VMH"),)
    names = IOR + ["L5"]
    with ms.using(mm):
        assert ms.active_map() is mm and ms.known("uwa")
        det = ms.detect(names)
        assert det.name == "uwa" and det.used["sacrum"] == ("L5",) and det.used["left ankle"] == ("LLM",)
        out, _ = ms.canonical_markers(_markers(names), "uwa")
        assert "SACR" in out and "LPSI" not in out
    assert ms.active_map() is None and not ms.known("uwa")


@pytest.mark.parametrize("text, field", [
    ("name = 'x'\n", "roles"),
    ("[roles]\nasis = '{s}A'\nheel = 'H'\ntoe = 'T'\nknee_lateral = 'K'\nankle_lateral = 'A'\n", "roles.psis"),
    ("[roles]\nasis = '{s}A'\nsacrum = 'S'\nheel = 'H'\ntoe = 'T'\nankle_lateral = 'A'\n", "roles.knee_lateral"),
    ("[roles]\nhip = 'X'\n", "roles"),
    ("[roles]\nasis = '{s}A'\nsacrum = 'S'\nheel = 'H'\ntoe = 'T'\nknee_lateral = 'K'\nankle_lateral = 'A'\n"
     "[hip]\nregression = 'bell'\n", "hip.regression"),
    ("[roles]\nasis = '{s}A'\nsacrum = 'S'\nheel = 'H'\ntoe = 'T'\nknee_lateral = 'K'\nankle_lateral = 'A'\n"
     "[hip]\nregression = 'davis'\nleg_length = {left = 9.0, right = 0.9}\n", "hip.leg_length"),
    ("[roles]\nasis = 3\n", "roles.asis"),
])
def test_marker_map_errors_name_the_field(tmp_path, text, field):
    p = tmp_path / "map.toml"
    p.write_text(text)
    with pytest.raises(InputError) as e:
        read_marker_map(p)
    assert e.value.field == field and e.value.path == p


def test_marker_map_unreadable(tmp_path):
    with pytest.raises(InputError, match="not found"):
        read_marker_map(tmp_path / "none.toml")
    (tmp_path / "bad.toml").write_text("[roles\n")
    with pytest.raises(InputError, match="not valid TOML"):
        read_marker_map(tmp_path / "bad.toml")


def test_corpus_sets_detected(shared):
    """The survey of the corpus' labels: each named set is detected on the trials that hold it."""
    from gaitlab.io.read import read_trial

    want = {"motonms__Walking1.c3d": "ior", "opensim__walking5.c3d": "cluster-medial",
            "pyc3dserver__codamotion_gaitwands_19970212.c3d": "codamotion",
            "pyc3dserver__Capture0002.c3d": "helen-hayes-lower", "motonms__Fast_Walking.c3d": "uwa-reltech"}
    for f, name in want.items():
        det = ms.detect(list(read_trial(shared("corpus", f)).markers))
        assert det.name == name and det.legs == ("left", "right"), f


def _pig_markers(shared):
    from gaitlab.io.read import read_trial

    trial = read_trial(shared("btkdata", "PiG/PiG_Motion3_FF.c3d"))
    keep = [f"{s}{m}" for s in "LR" for m in ("ASI", "PSI", "KNE", "ANK", "HEE", "TOE")]
    return {k: trial.markers[k] for k in keep}, float(trial.point_rate)


def test_named_set_through_the_kinematics_route_equals_pig(shared):
    """Known answer: Plug-in Gait markers (no wands) relabelled as the IOR set (LASI -> LASIS, LKNE -> LLE, LANK ->
    LLM, LHEE -> LCA, LTOE -> LVMH, ...) give exactly the kinematics of the same markers as Plug-in Gait; the
    detection is the set's name and noted."""
    from gaitlab.kinematics import detect_marker_set, sagittal_kinematics

    pig, rate = _pig_markers(shared)
    ren = {"ASI": "ASIS", "PSI": "PSIS", "KNE": "LE", "ANK": "LM", "HEE": "CA", "TOE": "VMH"}
    ior = {k[0] + ren[k[1:]]: v for k, v in pig.items()}
    assert detect_marker_set(list(ior)) == "ior"
    a = sagittal_kinematics(pig, rate, marker_set="pig")
    b = sagittal_kinematics(ior, rate)
    assert b.marker_set == "ior" and a.marker_set == "pig"
    for k in a.joint_angles:
        np.testing.assert_array_equal(a.joint_angles[k], b.joint_angles[k])
    for k in a.joint_centres:
        np.testing.assert_array_equal(a.joint_centres[k], b.joint_centres[k])
    assert any("marker set 'ior' detected" in n for n in b.notes)


def test_marker_map_wins_and_davis_hip(shared, tmp_path):
    """With a marker map in effect, detection returns its name even on Plug-in Gait labels; its Davis hip
    regression (leg lengths from the map) is used: same hips as sagittal_kinematics(hjc='davis', ...)."""
    from gaitlab.kinematics import detect_marker_set, sagittal_kinematics

    pig, rate = _pig_markers(shared)
    p = tmp_path / "map.toml"
    p.write_text('name = "pig-map"\n[roles]\nasis = "{s}ASI"\npsis = "{s}PSI"\nknee_lateral = "{s}KNE"\n'
                 'ankle_lateral = "{s}ANK"\nheel = "{s}HEE"\ntoe = "{s}TOE"\n'
                 '[hip]\nregression = "davis"\nleg_length = {left = 0.94, right = 0.95}\n')
    with ms.using(read_marker_map(p)):
        assert detect_marker_set(list(pig)) == "pig-map"
        b = sagittal_kinematics(pig, rate)
    a = sagittal_kinematics(pig, rate, marker_set="pig", hjc="davis",
                            hjc_params={"leg_length": {"left": 0.94, "right": 0.95}})
    assert b.marker_set == "pig-map"
    for k in a.joint_centres:
        np.testing.assert_array_equal(a.joint_centres[k], b.joint_centres[k])
    assert detect_marker_set(list(pig)) == "pig"


def test_kinematics_error_for_an_unknown_set_lists_roles():
    from gaitlab.kinematics import sagittal_kinematics

    with pytest.raises(InputError, match=r"still needs .*left knee .*the file's labels \(3\): A, B, LASIS"):
        sagittal_kinematics(_markers(["LASIS", "A", "B"]), 100.0)


def test_cli_marker_map_bad_file_is_one_line(tmp_path, capsys):
    from gaitlab.cli import main

    (tmp_path / "m.toml").write_text("[roles]\nasis = '{s}ASI'\n")
    with pytest.raises(SystemExit) as e:
        main(["id", str(tmp_path / "x.c3d"), "-o", str(tmp_path / "o"), "--marker-map", str(tmp_path / "m.toml")])
    err = capsys.readouterr().err
    assert e.value.code == 3 and err.count("\n") == 1 and "m.toml: roles.knee_lateral: the knee needs" in err


def test_id_phases_and_stiffness_take_a_marker_map(shared, tmp_path):
    """review item 23: ``--marker-map`` is a parameter of the id, phases and stiffness stages (phases and
    stiffness compute the kinematics through the id stage), recorded in their results.json; the map's set is
    the one the kinematics used."""
    import json

    from gaitlab.cli import main

    rec = shared("corpus", "motonms__Walking1.c3d")
    p = tmp_path / "map.toml"
    p.write_text(MAP)
    for cmd in ("id", "phases", "stiffness"):
        out = tmp_path / cmd
        assert main([cmd, str(rec), "-o", str(out), "--mass", "70", "--marker-map", str(p)]) in (0, None)
        res = json.loads((out / "results.json").read_text())
        assert res["marker_map"] == {"name": "uwa", "description": f"marker map {p}", "file": str(p)}
        assert res.get("marker_set") == "uwa" if cmd == "id" else any("uwa marker set" in w for w in res["warnings"])


_HYBRID_MAP = """
name = "hybrid"
[sides]
left = "L_"
right = "R_"
[roles]
asis = "{s}ASIS"
sacrum = "SACRUM"
knee_lateral = "{s}KNEE_LAT"
knee_medial = "{s}KNEE_MED"
ankle_lateral = "{s}ANK_LAT"
ankle_medial = "{s}ANK_MED"
heel = "{s}HEEL"
toe = ["{s}MT_1", "{s}MT_5"]
[static]
file = "static.c3d"
thigh = ["{s}THIGH_1", "{s}THIGH_2", "{s}THIGH_3", "{s}THIGH_4"]
shank = ["{s}SHANK_1", "{s}SHANK_2", "{s}SHANK_3", "{s}SHANK_4"]
"""


def _hybrid_leg(side_y):
    """Points of one leg standing (m, Z up): clusters, landmarks, foot."""
    y = side_y
    pts = {"THIGH_1": [0.05, y + 0.06, 0.75], "THIGH_2": [0.0, y + 0.08, 0.7], "THIGH_3": [0.06, y + 0.07, 0.62],
           "THIGH_4": [0.01, y + 0.09, 0.58], "SHANK_1": [0.05, y + 0.06, 0.38], "SHANK_2": [0.0, y + 0.07, 0.33],
           "SHANK_3": [0.05, y + 0.06, 0.25], "SHANK_4": [0.01, y + 0.07, 0.2], "KNEE_LAT": [0.0, y + 0.05, 0.5],
           "KNEE_MED": [0.0, y - 0.05, 0.5], "ANK_LAT": [0.0, y + 0.035, 0.08], "ANK_MED": [0.01, y - 0.035, 0.09],
           "HEEL": [-0.05, y, 0.05], "MT_1": [0.15, y - 0.03, 0.02], "MT_5": [0.14, y + 0.03, 0.02]}
    return {k: np.asarray(v, dtype=float) for k, v in pts.items()}

#: The hybrid test pelvis (m, lab frame).
_HYBRID_PELVIS = {"L_ASIS": [0.1, 0.12, 0.95], "R_ASIS": [0.1, -0.12, 0.95], "SACRUM": [-0.08, 0.0, 0.97]}


def _write_hybrid_static(tmp_path, n: int = 20) -> tuple[dict, dict[str, np.ndarray]]:
    """Both hybrid legs and the pelvis standing still for ``n`` frames, written to ``tmp_path/static.c3d`` with
    the marker map ``tmp_path/map.toml``; returns (legs, the static markers)."""
    from gaitlab.io.c3d import write_c3d
    from gaitlab.trial import Trial

    legs = {"L_": _hybrid_leg(0.1), "R_": _hybrid_leg(-0.1)}
    static = {f"{p}{k}": np.tile(v, (n, 1)) for p, leg in legs.items() for k, v in leg.items()}
    static |= {k: np.tile(v, (n, 1)) for k, v in _HYBRID_PELVIS.items()}
    write_c3d(Trial(point_rate=100.0, markers=static), tmp_path / "static.c3d")
    (tmp_path / "map.toml").write_text(_HYBRID_MAP)
    return legs, static


def test_marker_map_static_calibration_rebuilds_knee_and_ankle(tmp_path):
    """Known answer (CAST through a marker map's [static] table): the static trial holds the clusters and the
    epicondyle / malleolus markers; the walking trial only the clusters, each leg moved by known rigid motions.
    With the map, detection is complete and the knee / ankle points are the true landmarks in every frame."""
    legs, _ = _write_hybrid_static(tmp_path)
    mm = read_marker_map(tmp_path / "map.toml")
    assert sorted(mm.calibration) == sorted(f"{p}{k}" for p in legs for k in ("KNEE_LAT", "KNEE_MED", "ANK_LAT",
                                                                                  "ANK_MED"))
    assert "static trial static.c3d" in mm.description
    n = 30
    ang = np.deg2rad(np.linspace(0, 40, n))
    walk: dict[str, np.ndarray] = {}
    truth: dict[str, np.ndarray] = {}
    for p, leg in legs.items():
        for k, v in leg.items():  # the leg swings about the y axis through the hip and walks forward
            d = v - [0.0, 0.0, 0.9]
            x = np.cos(ang) * d[0] + np.sin(ang) * d[2] + np.linspace(0, 1, n)
            z = -np.sin(ang) * d[0] + np.cos(ang) * d[2] + 0.9
            traj = np.column_stack([x, np.full(n, v[1]), z])
            (truth if k in ("KNEE_LAT", "KNEE_MED", "ANK_LAT", "ANK_MED") else walk)[f"{p}{k}"] = traj
    walk |= {k: np.tile(v, (n, 1)) + np.column_stack([np.linspace(0, 1, n), np.zeros((n, 2))])
             for k, v in _HYBRID_PELVIS.items()}
    with ms.using(mm):
        det = ms.detect(list(walk))
        assert det.name == "hybrid" and det.legs == ("left", "right")
        out, _ = ms.canonical_markers(walk, "hybrid")
    np.testing.assert_allclose(out["LKNE"], truth["L_KNEE_LAT"], atol=1e-6)
    np.testing.assert_allclose(out["LKNE_2"], truth["L_KNEE_MED"], atol=1e-6)
    np.testing.assert_allclose(out["RANK"], truth["R_ANK_LAT"], atol=1e-6)
    np.testing.assert_allclose(out["RANK_2"], truth["R_ANK_MED"], atol=1e-6)
    from gaitlab.kinematics import sagittal_kinematics

    with ms.using(mm):  # through the kinematics route: the knee centre is the rebuilt epicondyles' midpoint
        kin = sagittal_kinematics(walk, 100.0, progression="none")
    assert kin.marker_set == "hybrid"
    np.testing.assert_allclose(kin.joint_centres_3d["l_knee"], 0.5 * (truth["L_KNEE_LAT"] + truth["L_KNEE_MED"]),
                               atol=1e-6)
    with pytest.raises(InputError, match="cluster markers"):  # a cluster marker the static trial lacks
        (tmp_path / "bad.toml").write_text(_HYBRID_MAP.replace("{s}THIGH_4", "{s}THIGH_9"))
        read_marker_map(tmp_path / "bad.toml")


def test_static_landmark_sliding_on_its_cluster_is_refused(tmp_path):
    """Review 2 #11: a static-trial landmark that moves against its cluster (L_KNEE_LAT drifting 10 mm over the
    20 frames: rms 3.0 mm about its mean) is refused naming the landmark, the cluster and the file (before: averaged
    and used without a word); the accepted map's description gives each landmark's rms and frame count."""
    from gaitlab.io.c3d import write_c3d
    from gaitlab.trial import Trial

    _, static = _write_hybrid_static(tmp_path)
    assert "L_KNEE_LAT 0.0 mm / 20" in read_marker_map(tmp_path / "map.toml").description
    static["L_KNEE_LAT"] = static["L_KNEE_LAT"] + np.column_stack([np.linspace(0, 0.01, 20), np.zeros((20, 2))])
    write_c3d(Trial(point_rate=100.0, markers=static), tmp_path / "static.c3d")
    with pytest.raises(InputError, match=r"L_KNEE_LAT moves against the cluster .*static.c3d \(rms 3.0 mm") as exc:
        read_marker_map(tmp_path / "map.toml")
    assert exc.value.field == "static.thigh" and "map.toml" in str(exc.value)


def test_uwa_set_uses_the_labs_hip_knee_and_ankle(shared):
    """motonms__Fast_Walking.c3d through the kinematics route: set 'uwa-reltech'; the hip, knee and ankle centres
    are exactly the UWA model's (rebuilt from PROCESSING by the reader): OptimalHip in the pelvis, the knee on
    the helical axis, the malleoli midpoint -- not Harrington's hip (18 / 33 mm away on this trial)."""
    from gaitlab.io.read import read_trial
    from gaitlab.kinematics import apply_rotation, sagittal_kinematics

    trial = read_trial(shared("corpus", "motonms__Fast_Walking.c3d"))
    m = trial.markers
    kin = sagittal_kinematics(m, trial.point_rate)
    assert kin.marker_set == "uwa-reltech" and kin.legs == ("left", "right")
    assert any("marker set's own" in n for n in kin.notes)
    for s in "LR":
        want = {"hip": m[f"{s}HJC_cast"], "knee": m[f"{s}KJC_cast"],
                "ankle": 0.5 * (m[f"{s}LMAL_cast"] + m[f"{s}MMAL_cast"])}
        for joint, pts in want.items():
            np.testing.assert_allclose(kin.joint_centres_3d[f"{s.lower()}_{joint}"],
                                       apply_rotation(pts, kin.rotation), atol=1e-12, equal_nan=True)


def test_nih_kgc_walking_trial_names_the_static_landmarks():
    """The NIH knee grand challenge walking labels (clusters, no epicondyle / malleolus marker): set 'nih-kgc' is
    the closest and the error names the static-trial landmarks (LKneeLateral ...) and the static calibration
    they need; with those landmarks present the set is complete."""
    names = [f"{s}{m}" for s in "LR" for m in ("Asis", "Psis", "ThighSuperior", "ThighInferior", "ThighLateral",
                                               "ShankSuperior", "ShankInferior", "ShankLateral", "Heel", "Toe")]
    with pytest.raises(InputError) as e:
        ms.detect(names)
    msg = e.value.one_line()
    assert "closest 'nih-kgc' still needs left knee" in msg and "LKneeLateral + LKneeMedial" in msg
    assert "static calibration trial" in msg
    full = names + [f"{s}{m}" for s in "LR" for m in ("KneeLateral", "KneeMedial", "AnkleLateral", "AnkleMedial")]
    det = ms.detect(full)
    assert det.name == "nih-kgc" and det.used["left knee"] == ("LKneeLateral", "LKneeMedial")


def test_markersets_is_pure():
    """Review 2 #2: gaitlab.markersets reads no file (the marker map and its static trial are read by
    gaitlab.io.marker_map): importing it loads no reader, and it has no read_marker_map / load of its own."""
    import subprocess
    import sys

    code = "import sys, gaitlab.markersets; print(sorted(m for m in sys.modules if m.startswith('gaitlab.io')))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
    assert not hasattr(ms, "read_marker_map") and not hasattr(ms, "load")
