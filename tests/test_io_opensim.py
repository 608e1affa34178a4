"""OpenSim readers / writers (gaitlab.io.opensim) on the opensim-models example files.

Expected values were read off the files' headers and first rows by hand; the body-weight check
uses the body masses summed from subject01.osim (72.6 kg).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from gaitlab.errors import InputError
from gaitlab.io.opensim import (
    R_OPENSIM,
    ExternalForce,
    external_loads_datafile,
    osim_body_masses,
    read_external_loads,
    read_grf_trial,
    read_storage,
    read_trc,
    write_storage,
    write_trc,
)
from gaitlab.trial import Trial

G = 9.81


# ----------------------------------------------------------------------------- TRC
def test_trc_subject01(shared):
    """subject01_walk1.trc header: 60 Hz, 151 frames, 41 markers, mm.

    Row 1 R.ASIS = (617.24762, 1055.27502, 170.78198) mm in the file.
    """
    t = read_trc(shared("opensim", "gait2354/subject01_walk1.trc"))
    assert t.point_rate == 60.0 and t.n_frames == 151 and len(t.markers) == 41
    assert list(t.markers)[:3] == ["R.ASIS", "L.ASIS", "V.Sacral"]
    # Y-up file -> Z-up gaitlab: (x, y, z)_file -> (x, -z, y)
    np.testing.assert_allclose(t.markers["R.ASIS"][0], [0.61724762, -0.17078198, 1.05527502], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(t.lab_rotation, R_OPENSIM)
    assert np.linalg.det(t.lab_rotation) == pytest.approx(1.0)
    # right markers are on the right (negative Y); the ASIS are ahead (+X) of the sacrum; the walk is
    # on a treadmill (sacrum stays within 10 cm; both feet are on the instrumented belts throughout)
    assert np.nanmean(t.markers["R.ASIS"][:, 1]) < np.nanmean(t.markers["L.ASIS"][:, 1])
    assert np.all(t.markers["R.ASIS"][:, 0] > t.markers["V.Sacral"][:, 0] + 0.1)
    assert np.ptp(t.markers["V.Sacral"][:, 0]) < 0.1
    assert t.start_time == 0.0


def test_trc_static(shared):
    """subject01_static.trc header: 60 Hz, 300 frames, 49 markers."""
    t = read_trc(shared("opensim", "gait2354/subject01_static.trc"))
    assert (t.point_rate, t.n_frames, len(t.markers)) == (60.0, 300, 49)


def test_trc_round_trip(shared, tmp_path):
    """read -> write -> read reproduces every marker (repr precision; tolerance 1e-12 m for the mm scaling)."""
    t = read_trc(shared("opensim", "gait2354/subject01_walk1.trc"))
    out = write_trc(t, tmp_path / "w.trc")
    t2 = read_trc(out)
    assert list(t2.markers) == list(t.markers) and t2.point_rate == t.point_rate
    for m in t.markers:
        np.testing.assert_allclose(t2.markers[m], t.markers[m], rtol=0, atol=1e-12, equal_nan=True)
    np.testing.assert_array_equal(t2.lab_rotation, t.lab_rotation)


def test_trc_round_trip_synthetic_gaps(tmp_path):
    """A synthetic trial with a gap and metre units survives write -> read exactly (NaN kept)."""
    rng = np.random.default_rng(1)
    a = rng.normal(size=(20, 3))
    a[5:8] = np.nan
    tr = Trial(point_rate=100.0, markers={"RHEE": a, "LHEE": a + [0, 0.2, 0]}, start_time=0.5)
    back = read_trc(write_trc(tr, tmp_path / "s.trc", units="m"), fix_handedness=False)
    # a gaitlab-frame trial is written in OpenSim's frame and read back into gaitlab's: identical
    np.testing.assert_array_equal(back.markers["RHEE"], a)
    assert back.start_time == 0.5 and back.n_frames == 20


# ----------------------------------------------------------------------------- Storage
def test_storage_id_sto(shared):
    """subject01_walk_ID.sto: 151 x 11, inDegrees=no; row 1: time -5e-7 s, pelvis_tilt_moment 2.02122553."""
    df, h = read_storage(shared("opensim", "gait10dof18musc/subject01_walk_ID.sto"))
    assert df.shape == (151, 11)
    assert h["name"] == "Inverse Dynamics Generalized Forces" and h["inDegrees"] == "no" and h["version"] == "1"
    assert df["time"].iloc[0] == -0.0000005
    assert df["pelvis_tilt_moment"].iloc[0] == 2.02122553
    assert "ankle_angle_r_moment" in df.columns


def test_storage_ik_degrees(shared):
    """IK .mot: degrees kept by default; to_radians converts angles, not pelvis_tx/ty.

    Row 1 of the file: hip_flexion_r -29.10815989 deg, pelvis_tx 0.61213494 m.
    """
    path = shared("opensim", "gait10dof18musc/subject01_walk_IK.mot")
    deg, h = read_storage(path)
    assert h["inDegrees"] == "yes" and deg["hip_flexion_r"].iloc[0] == -29.10815989
    assert h["comments"] == ["", "Units are S.I. units (second, meters, Newtons, ...)", "Angles are in degrees."]
    rad, h2 = read_storage(path, to_radians=True)
    assert rad["hip_flexion_r"].iloc[0] == pytest.approx(np.deg2rad(-29.10815989), rel=1e-15)
    assert rad["pelvis_tx"].iloc[0] == 0.61213494 and rad["pelvis_ty"].iloc[0] == 1.0179025
    assert h2["inDegrees"] == "no"


def test_storage_quaternions(shared):
    """OpenSim-4 walking_orientations.sto (DataType=Quaternion): 2432 rows, 8 IMUs -> 32 columns, unit quaternions."""
    df, h = read_storage(shared("opensim", "opensense/walking_orientations.sto"))
    assert h["DataType"] == "Quaternion" and h["version"] == "3" and "name" not in h
    assert df.shape == (2432, 33)
    q = df[[f"pelvis_imu_{c}" for c in "wxyz"]].to_numpy()
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-6)
    assert df["torso_imu_w"].iloc[0] == 0.5105588968224414


@pytest.mark.parametrize("file", ["gait10dof18musc/subject01_walk_ID.sto", "gait10dof18musc/subject01_walk_IK.mot",
                                  "gait2354/subject01_walk1_grf.mot", "opensense/walking_orientations.sto"])
def test_storage_round_trip_exact(shared, tmp_path, file):
    """read -> write -> read is float-exact (0 difference) and a second write is byte-identical."""
    df, h = read_storage(shared("opensim", file))
    a = write_storage(df, tmp_path / "a.sto", h)
    df2, h2 = read_storage(a)
    pd.testing.assert_frame_equal(df2, df, check_exact=True)
    expected = dict(h)
    for k, v in (("nRows", str(len(df))), ("nColumns", h.get("nColumns"))):
        if k in h:
            expected[k] = v
    assert h2 == expected
    b = write_storage(df2, tmp_path / "b.sto", h2)
    assert a.read_bytes() == b.read_bytes()


def test_storage_round_trip_synthetic(tmp_path):
    """Random floats incl. NaN, subnormal-range and the largest accepted magnitudes survive exactly."""
    from gaitlab.io.tables import MAX_ABS_VALUE

    rng = np.random.default_rng(0)
    df = pd.DataFrame({"time": np.arange(50) / 7.0, "a": rng.normal(size=50) * 1e-300,
                       "b": rng.uniform(-1, 1, size=50) * MAX_ABS_VALUE, "c": rng.normal(size=50)})
    df.loc[3, "c"] = np.nan
    back, _ = read_storage(write_storage(df, tmp_path / "x.mot", {"inDegrees": "no"}))
    pd.testing.assert_frame_equal(back, df, check_exact=True)


def test_storage_refuses_values_beyond_range(tmp_path):
    """A finite cell of 1e300 (beyond MAX_ABS_VALUE = 1e15) is refused naming line and column: such values
    overflow to inf in downstream arithmetic (the fuzz battery's dflow 1e308 case)."""
    p = tmp_path / "big.mot"
    p.write_text("name\nendheader\ntime\ta\n0\t1\n0.1\t1e300\n")
    with pytest.raises(InputError, match="a: line 5: value 1e[+]300 is beyond"):
        read_storage(p)


# ----------------------------------------------------------------------------- ExternalLoads + GRF
@pytest.mark.parametrize("xml", ["gait10dof18musc/subject01_walk_grf.xml", "gait2354/subject01_walk1_grf.xml"])
def test_external_loads(shared, xml):
    """Both ExternalLoads files: right -> calcn_r (ground_force_v/p, ground_torque_), left -> calcn_l (1_ prefix)."""
    right, left = read_external_loads(shared("opensim", xml))
    assert right == ExternalForce("right", "calcn_r", "ground", "ground", "ground_force_v", "ground_force_p",
                                  "ground_torque_", "Unassigned", False)
    assert (left.applied_to_body, left.force_identifier, left.torque_identifier) == \
        ("calcn_l", "1_ground_force_v", "1_ground_torque_")
    assert external_loads_datafile(shared("opensim", xml)).endswith("_grf.mot")


def test_grf_trial(shared):
    """GRF .mot: 600 Hz, 1501 rows; first row right force (101.5119767, 745.4661142, -47.44870554) N (Y up, Z right)."""
    g = read_grf_trial(shared("opensim", "gait10dof18musc/subject01_walk_grf.mot"),
                       shared("opensim", "gait10dof18musc/subject01_walk_grf.xml"))
    assert [fp.name for fp in g.force_plates] == ["calcn_r", "calcn_l"]
    assert g.point_rate == pytest.approx(600.0) and g.analog_rate == g.point_rate
    r = g.force_plates[0]
    assert r.force.shape == (1501, 3)
    np.testing.assert_allclose(r.force[0], [101.5119767, 47.44870554, 745.4661142])
    np.testing.assert_allclose(r.cop[0], [0.37898285, -0.12774652, -0.0075])
    np.testing.assert_allclose(r.free_moment[0], [0.0, 0.0, 13.53783445])
    assert np.all(np.isnan(r.cop[np.abs(r.force[:, 2]) < 20.0]))


def test_grf_weight_matches_model(shared):
    """Mean total vertical GRF over the 2.5 s walk / g equals the model mass within 3 %.

    Model mass: sum of subject01.osim body masses = 72.6 kg (both models); measured 72.92 kg
    (the walk is over plates throughout, so the mean vertical force is body weight plus the
    small net vertical acceleration).
    """
    mass = sum(osim_body_masses(shared("opensim", "gait10dof18musc/subject01.osim")).values())
    assert mass == pytest.approx(72.6, abs=0.01)
    assert sum(osim_body_masses(shared("opensim", "gait2354/subject01_simbody.osim")).values()) == \
        pytest.approx(mass, abs=0.01)
    g = read_grf_trial(shared("opensim", "gait2354/subject01_walk1_grf.mot"),
                       shared("opensim", "gait2354/subject01_walk1_grf.xml"))
    fz = sum(fp.force[:, 2] for fp in g.force_plates)
    assert np.mean(fz) / G == pytest.approx(mass, rel=0.03)
    # vertical force is always upward (force on the body) and peaks near 1.2 body weights
    assert np.all(fz > 0) and 1.0 < fz.max() / (mass * G) < 1.5


# ----------------------------------------------------------------------------- bad input
TRC_HEAD = ("PathFileType\t4\t(X/Y/Z)\tx.trc\n"
            "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n"
            "{rate}\t{rate}\t{n}\t2\t{units}\t{rate}\t1\t{n}\n"
            "Frame#\tTime\tA\t\t\tB\t\t\n\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n\n")


def _trc(tmp_path, rows, n=None, units="mm", rate="100.00"):
    p = tmp_path / "x.trc"
    p.write_text(TRC_HEAD.format(rate=rate, n=len(rows) if n is None else n, units=units) + "\n".join(rows) + "\n")
    return p


def _rows(k=4, dt=0.01):
    return [f"{i + 1}\t{i * dt:.3f}\t1\t2\t3\t4\t5\t6" for i in range(k)]


@pytest.mark.parametrize("case, match", [
    ("frames", "NumFrames: 4 data rows but NumFrames = 9"),
    ("units", "Units: Units 'furlong'"),
    ("cell", "B.X: line 9: cell 'x' is not a number"),
    ("ragged", "line 8 has 9 cells; expected 8"),
    ("rate", "DataRate: sampling rate 0.0 Hz"),
    ("rate_mismatch", "DataRate: time column implies 50 Hz but DataRate = 100"),
    ("allnan", "every marker is missing"),
])
def test_trc_bad_input(tmp_path, case, match):
    rows = _rows()
    kw = {}
    if case == "frames":
        kw["n"] = 9
    elif case == "units":
        kw["units"] = "furlong"
    elif case == "cell":
        rows[2] = rows[2].replace("\t4\t", "\tx\t")
    elif case == "ragged":
        rows[1] += "\t7"
    elif case == "rate":
        kw["rate"] = "0"
    elif case == "rate_mismatch":
        rows = _rows(dt=0.02)
    elif case == "allnan":
        rows = [f"{i + 1}\t{i * 0.01:.3f}" + "\t" * 6 for i in range(4)]
    with pytest.raises(InputError, match=match):
        read_trc(_trc(tmp_path, rows, **kw))


@pytest.mark.parametrize("n, field", [("-inf", "NumFrames"), ("1e400", "NumFrames"), ("nan", "NumFrames"),
                                      ("4.5", "NumFrames"), ("0", "NumFrames"), ("1e8", "NumFrames")])
def test_trc_header_counts_are_strict(tmp_path, n, field):
    """Regression (fuzz battery, seed 0, trc case 7321): NumFrames / NumMarkers go through the shared
    parse_number -- '-inf' used to raise OverflowError from int(float()); a fraction was silently
    truncated.  Each is an InputError naming the header key; 1..1e7 frames are accepted."""
    with pytest.raises(InputError) as exc:
        read_trc(_trc(tmp_path, _rows(), n=n))
    assert exc.value.field == field and "\n" not in str(exc.value)


def test_storage_bad_input(tmp_path):
    p = tmp_path / "s.sto"
    p.write_text("name\nversion=1\ntime\ta\n0\t1\n")
    with pytest.raises(InputError, match="header: no 'endheader'"):
        read_storage(p)
    p.write_text("name\nnRows=3\nendheader\ntime\ta\n0\t1\n0.1\t2\n")
    with pytest.raises(InputError, match="nRows: header says 3, file has 2"):
        read_storage(p)
    p.write_text("name\nendheader\ntime\ta\n0\t1\n0.1\n")
    with pytest.raises(InputError, match="line 5 has 1 cells; expected 2"):
        read_storage(p)
    p.write_text("name\nendheader\nt\ta\n0\t1\n")
    with pytest.raises(InputError, match="time: first column"):
        read_storage(p)
    p.write_text("name\nendheader\ntime\ta\n0\tNaN\n0.1\tNaN\n")
    with pytest.raises(InputError, match="a: column holds no finite value"):
        read_storage(p)
    p.write_text("name\ninDegrees=yes\nendheader\ntime\tground_force_vx\n0\t1\n")
    with pytest.raises(InputError, match="inDegrees: inDegrees=yes but columns"):
        read_storage(p, to_radians=True)
    p.write_text("")
    with pytest.raises(InputError, match="empty file"):
        read_storage(p)
    with pytest.raises(InputError, match="time: first column"):
        write_storage(pd.DataFrame({"a": [1.0]}), tmp_path / "o.sto")


XML_OK = """<?xml version="1.0"?><OpenSimDocument><ExternalLoads name="x"><objects>
<ExternalForce name="right"><applied_to_body>calcn_r</applied_to_body>{extra}
<force_identifier>ground_force_v</force_identifier><point_identifier>ground_force_p</point_identifier>
<torque_identifier>ground_torque_</torque_identifier></ExternalForce></objects></ExternalLoads></OpenSimDocument>"""


def test_external_loads_bad_input(tmp_path):
    p = tmp_path / "l.xml"
    p.write_text('<?xml version="1.0"?><!DOCTYPE lolz [<!ENTITY lol "lol"><!ENTITY lol2 "&lol;&lol;&lol;">]>'
                 "<ExternalLoads>&lol2;</ExternalLoads>")
    with pytest.raises(InputError, match="forbidden XML construct"):
        read_external_loads(p)
    p.write_text("<ExternalLoads><ExternalForce>")
    with pytest.raises(InputError, match="malformed XML"):
        read_external_loads(p)
    p.write_text(XML_OK.replace("<applied_to_body>calcn_r</applied_to_body>", "").format(extra=""))
    with pytest.raises(InputError, match="applied_to_body: ExternalForce 'right' has no applied_to_body"):
        read_external_loads(p)
    p.write_text("<OpenSimDocument><Model/></OpenSimDocument>")
    with pytest.raises(InputError, match="ExternalLoads"):
        read_external_loads(p)


def test_grf_trial_bad_mapping(tmp_path):
    """XML naming columns the storage lacks, or a load expressed in a body frame, is refused."""
    mot = tmp_path / "g.mot"
    write_storage(pd.DataFrame({"time": [0.0, 0.01], "ground_force_vx": [0.0, 1.0], "ground_force_vy": [700.0, 701.0],
                                "ground_force_vz": [0.0, 0.0]}), mot, {})
    xml = tmp_path / "l.xml"
    xml.write_text(XML_OK.format(extra=""))
    with pytest.raises(InputError, match="point_identifier: columns \\['ground_force_px'"):
        read_grf_trial(mot, xml)
    xml.write_text(XML_OK.format(extra="<force_expressed_in_body>calcn_r</force_expressed_in_body>"))
    with pytest.raises(InputError, match="only 'ground' is supported"):
        read_grf_trial(mot, xml)


@pytest.mark.parametrize("reader, file", [
    (read_trc, "gait2354/subject01_walk1.trc"),
    (read_storage, "gait10dof18musc/subject01_walk_IK.mot"),
    (read_storage, "opensense/walking_orientations.sto"),
    (read_external_loads, "gait10dof18musc/subject01_walk_grf.xml"),
])
def test_corrupted_files_fail_cleanly(shared, tmp_path, reader, file):
    """Truncated copies (5 offsets), random bytes and an empty file: InputError (naming the file) or a valid read."""
    raw = shared("opensim", file).read_bytes()
    rng = np.random.default_rng(3)
    variants = [raw[: int(len(raw) * f)] for f in (0.0005, 0.01, 0.1, 0.5, 0.97)] + [b""]
    for k in range(6):
        b = bytearray(raw)
        pos = int(rng.integers(0, min(len(b), 400) if k % 2 else len(b)))
        b[pos: pos + 30] = rng.integers(0, 256, size=len(b[pos: pos + 30]), dtype=np.uint8).tobytes()
        variants.append(bytes(b))
    for k, data in enumerate(variants):
        p = tmp_path / f"{k}_{file.rsplit('/', 1)[1]}"
        p.write_bytes(data)
        try:
            reader(p)
        except InputError as exc:
            assert exc.path == p
