"""Reference-table readers (gaitlab.io.tables) on the real files, plus bad-input cases.

Expected values below were read off the files by hand (first data rows, row counts) or
follow from the file's documented layout; each test says which.
"""

from __future__ import annotations

import numpy as np
import pytest

from gaitlab.errors import InputError
from gaitlab.events import CONTACT_THRESHOLD_N
from gaitlab.io import tables
from gaitlab.io.tables import (
    LEG2D_MARKERS,
    LEG2D_REFERENCE_COLUMNS,
    LEG2D_SUBJECT_MASS_KG,
    WINTER_DT_S,
    WINTER_MARKERS,
    read_leg2d,
    read_leg2d_reference,
    read_winter,
)


# ----------------------------------------------------------------------------- leg2d
@pytest.fixture
def leg2d(shared):
    return read_leg2d(shared("gaitanalysistoolkit", "leg2d_rawdata.txt"))


def test_leg2d_layout(leg2d):
    """301 rows at 100 Hz from t = 7.00 s (file's time column), the 6 markers of leg2d.m, mass 67.2 kg."""
    assert leg2d.n_frames == 301
    assert leg2d.point_rate == pytest.approx(100.0, rel=1e-9)
    assert leg2d.start_time == pytest.approx(7.0)
    assert tuple(leg2d.markers) == LEG2D_MARKERS
    assert leg2d.subject.mass == LEG2D_SUBJECT_MASS_KG == 67.2
    assert np.linalg.det(leg2d.lab_rotation) == pytest.approx(1.0)


def test_leg2d_first_row_and_frame(leg2d):
    """First data row of the file: RSHO (0.66164, 1.3865), RMT5 (0.76615, 0.04872) m -> (x, 0, y)."""
    np.testing.assert_allclose(leg2d.markers["RSHO"][0], [0.66164, 0.0, 1.3865])
    np.testing.assert_allclose(leg2d.markers["RMT5"][0], [0.76615, 0.0, 0.04872])
    for xyz in leg2d.markers.values():
        assert np.all(xyz[np.isfinite(xyz[:, 0]), 1] == 0.0)
    # missing samples per marker counted in the file: RSHO 1, RGTRO 2, RLEK 3, RLM 5, RHEE 0, RMT5 0
    counts = {m: int(np.isnan(v[:, 0]).sum()) for m, v in leg2d.markers.items()}
    assert counts == {"RSHO": 1, "RGTRO": 2, "RLEK": 3, "RLM": 5, "RHEE": 0, "RMT5": 0}


def test_leg2d_force_plate(leg2d):
    """Force = (ForX, 0, ForY) on the foot; COP reproduces MomZ = x_cop * ForY exactly (leg2d.m semantics)."""
    fp = leg2d.force_plates[0]
    assert fp.name == "FP2" and fp.rate == leg2d.point_rate
    assert fp.force.shape == (301, 3)
    assert np.nanmax(fp.force[:, 2]) == pytest.approx(702.20793)  # max ForY in the file
    np.testing.assert_allclose(fp.force[0], [-2.55215, 0.0, -0.30846])
    loaded = np.isfinite(fp.cop[:, 0])
    assert np.all(np.abs(fp.force[loaded, 2]) >= CONTACT_THRESHOLD_N)
    assert not np.any(np.isfinite(fp.cop[np.abs(fp.force[:, 2]) < CONTACT_THRESHOLD_N]))
    np.testing.assert_allclose(fp.cop[loaded, 0] * fp.force[loaded, 2], leg2d.analogs["FP2.MomZ"][loaded],
                               rtol=1e-12, atol=1e-12)
    # the COP lies under the foot: from heel - 5 cm to 5th metatarsal + 10 cm (the toes; measured:
    # heel + 2.1 cm at the earliest, MT5 + 8.7 cm at push-off).  A sign error would put it ~1 m off.
    heel, mt5 = leg2d.markers["RHEE"][loaded, 0], leg2d.markers["RMT5"][loaded, 0]
    assert np.all(fp.cop[loaded, 0] > heel - 0.05) and np.all(fp.cop[loaded, 0] < mt5 + 0.10)


def test_leg2d_reference_mat_equals_csv(shared, leg2d):
    """The .mat and the DERIVED csv hold the same 301 x 15 numbers (csv has 10 significant digits: atol 1e-8)."""
    mat = read_leg2d_reference(shared("gaitanalysistoolkit", "leg2d_refresults.mat"),
                               time=leg2d.start_time + leg2d.time)
    csv = read_leg2d_reference(shared("gaitanalysistoolkit", "leg2d_refresults_DERIVED.csv"))
    assert list(mat.columns) == ["time_s", *LEG2D_REFERENCE_COLUMNS] == list(csv.columns)
    assert mat.shape == (301, 16)
    np.testing.assert_allclose(mat.to_numpy(), csv.to_numpy(), atol=1e-8, rtol=0)
    assert mat.attrs["units"]["ankle_moment_Nm_kg"] == "N.m/kg"
    assert mat.attrs["units"]["knee_angle_rad"] == "rad"
    assert "plantarflexion positive" in mat.attrs["sign_convention"]
    # first row of refresults.mat
    assert mat["hip_angle_rad"].iloc[0] == pytest.approx(0.3859160466, abs=1e-9)
    nomat = read_leg2d_reference(shared("gaitanalysistoolkit", "leg2d_refresults.mat"))
    assert "time_s" not in nomat.columns


# ----------------------------------------------------------------------------- Winter
def test_winter_table_a1(shared):
    """Table A.1 (cm): 106 frames; first row rib cage (46.98, 104.41) cm, toe last row (287.77, 4.52) cm."""
    w = read_winter(shared("bmc", "WinterTableA1.txt"))
    assert w.n_frames == 106
    assert tuple(w.markers) == WINTER_MARKERS
    assert w.point_rate == pytest.approx(1 / WINTER_DT_S)
    np.testing.assert_allclose(w.markers["RRIB"][0], [0.4698, 0.0, 1.0441])
    np.testing.assert_allclose(w.markers["RTOE"][-1], [2.8777, 0.0, 0.0452])
    assert not any("header says" in n for n in w.provenance["notes"])


def test_winter_wn35b_metres_despite_header(shared):
    """wn35b.txt: units row says cm, values are m; first-row hip (0.4494103, 0.7891239) m kept as m, note recorded."""
    w = read_winter(shared("bmc", "wn35b.txt"))
    assert w.n_frames == 106
    np.testing.assert_allclose(w.markers["RHIP"][0], [0.4494103, 0.0, 0.7891239])
    assert any("header says cm but values are m" in n for n in w.provenance["notes"])


def test_winter_files_are_the_same_stride(shared):
    """Both Winter files hold the same stride: markers matched by file order agree within 2 cm.

    (Measured max difference 1.54 cm, toe x; this also confirms that wn35b's 3rd marker,
    labelled 'Tib.Epic.', is Table A.1's 'RIGHT KNEE'.)
    """
    a = read_winter(shared("bmc", "WinterTableA1.txt"))
    b = read_winter(shared("bmc", "wn35b.txt"))
    for m in WINTER_MARKERS:
        assert np.max(np.abs(a.markers[m] - b.markers[m])) < 0.02, m


# ----------------------------------------------------------------------------- bad input
LEG2D_HEADER = "% " + "\t".join(["TimeStamp"] + [f"{m}.Pos{a}" for m in LEG2D_MARKERS for a in "XY"]
                                + ["FP2.ForX", "FP2.ForY", "FP2.MomZ"])


def _leg2d_rows(n=5, dt=0.01):
    return ["\t".join([f"{7 + i * dt:.6f}"] + ["0.5"] * 12 + ["1.0", "700.0", "300.0"]) for i in range(n)]


def _write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.mark.parametrize("case, match", [
    ("empty", "empty file"),
    ("ragged", "line 4 has 15 cells; expected 16"),
    ("nonnumeric", "RLM.PosX: line 3: cell 'abc' is not a number"),
    ("missing_column", "missing \\['FP2.MomZ'\\]"),
    ("nan_column", "RHEE.PosY: column holds no finite value"),
    ("time_backwards", "not strictly increasing"),
    ("absurd_rate", "sampling rate .* expected 0.1 to 100000"),
    ("no_header", "first line must be"),
])
def test_leg2d_bad_input(tmp_path, case, match):
    rows = _leg2d_rows()
    header = LEG2D_HEADER
    if case == "empty":
        text = ""
    elif case == "ragged":
        rows[2] = rows[2].rsplit("\t", 1)[0]
        text = "\n".join([header, *rows])
    elif case == "nonnumeric":
        cells = rows[1].split("\t")
        cells[7] = "abc"
        rows[1] = "\t".join(cells)
        text = "\n".join([header, *rows])
    elif case == "missing_column":
        text = "\n".join([header.rsplit("\t", 1)[0], *rows])
    elif case == "nan_column":
        rows = [r.split("\t") for r in rows]
        for r in rows:
            r[10] = "NaN"
        text = "\n".join([header, *("\t".join(r) for r in rows)])
    elif case == "time_backwards":
        rows[3], rows[2] = rows[2], rows[3]
        text = "\n".join([header, *rows])
    elif case == "absurd_rate":
        text = "\n".join([header, *_leg2d_rows(dt=100.0)])
    else:
        text = "\n".join(rows)
    p = _write(tmp_path, "raw.txt", text)
    with pytest.raises(InputError, match=match) as exc:
        read_leg2d(p)
    assert exc.value.path == p


def test_winter_bad_input(tmp_path):
    """Wrong header, implausible units, and a time column that does not match dt = 0.0143 s."""
    p = _write(tmp_path, "w.txt", "hello\n1 2\n3 4\n5 6\n")
    with pytest.raises(InputError, match="expected Winter Table A.1"):
        read_winter(p)
    head = ("'FRAME' 'TIME' 'RIB CAGE' 'RIGHT HIP' 'RIGHT KNEE' 'RIGHT FIBULA' 'RIGHT ANKLE' 'RIGHT HEEL' "
            "'RIGHT MT5' 'RIGHT TOE'\n 'N' 'S'" + " 'X' 'Y'" * 8 + "\n")
    good = "".join(f"{i + 1} {i * 0.0143:.4f}" + " 50 80" * 8 + "\n" for i in range(5))
    assert read_winter(_write(tmp_path, "ok.txt", head + good)).n_frames == 5
    bad_units = "".join(f"{i + 1} {i * 0.0143:.4f}" + " 5 8" * 8 + "\n" for i in range(5))
    with pytest.raises(InputError, match="RHIP.Y: hip height 8"):
        read_winter(_write(tmp_path, "u.txt", head + bad_units))
    bad_dt = "".join(f"{i + 1} {i * 0.02:.4f}" + " 50 80" * 8 + "\n" for i in range(5))
    with pytest.raises(InputError, match="TIME: time spans"):
        read_winter(_write(tmp_path, "t.txt", head + bad_dt))


def test_leg2d_reference_bad_input(tmp_path):
    p = _write(tmp_path, "r.csv", "a,b\n1,2\n")
    with pytest.raises(InputError, match="header"):
        read_leg2d_reference(p)
    m = tmp_path / "bad.mat"
    m.write_bytes(b"MATLAB 5.0 MAT-file garbage" + bytes(200))
    with pytest.raises(InputError, match="mat"):
        read_leg2d_reference(m)


# ----------------------------------------------------------------------------- gaitmap
def test_gaitmap_mocap(shared):
    """mocap_sample.csv: 3870 frames, 6 markers; row 0 L_TOE = (33006.83984375, 10512.23828125, 55.702339...) mm."""
    t = tables.read_gaitmap_mocap(shared("gaitmap", "mocap_sample.csv"))
    assert t.n_frames == 3870 and t.point_rate == 100.0
    assert list(t.markers) == ["L_TOE", "R_TOE", "L_FCC", "R_FCC", "R_FM5", "L_FM5"]
    np.testing.assert_allclose(t.markers["L_TOE"][0], [33.00683984375, 10.51223828125, 0.05570233917236328])
    # heels near the floor (Z up, m): 3-30 cm
    assert 0.02 < np.nanmin(t.markers["L_FCC"][:, 2]) < np.nanmax(t.markers["L_FCC"][:, 2]) < 0.35


def test_gaitmap_imu(shared):
    """imu_sample.csv: 2 sensors x 7928 samples at 204.8 Hz; row 0 left gyr_x -0.11240170597252427 deg/s -> rad/s."""
    d = tables.read_gaitmap_imu(shared("gaitmap", "imu_sample.csv"))
    assert list(d) == ["left_sensor", "right_sensor"]
    left = d["left_sensor"]
    assert left.shape == (7928, 7) and left.attrs["rate"] == 204.8
    assert left["acc_x"].iloc[0] == 0.8808107066241624
    assert left["gyr_x"].iloc[0] == pytest.approx(np.deg2rad(-0.11240170597252427), rel=1e-15)
    assert left["time"].iloc[-1] == pytest.approx(7927 / 204.8)
    # a foot at rest at the start: |acc| ~ g
    assert abs(np.linalg.norm(left[["acc_x", "acc_y", "acc_z"]].iloc[0]) - 9.81) < 0.5


def test_gaitmap_imu_ms(shared):
    """imu_sample_ms_left.csv: one sensor, 7000 samples (index 23000-29999), 102.4 Hz default."""
    d = tables.read_gaitmap_imu(shared("gaitmap", "imu_sample_ms_left.csv"))
    df = d["left_sensor"]
    assert df.shape == (7000, 8) and df.attrs["rate"] == 102.4
    assert df["sample"].iloc[0] == 23000 and df["sample"].iloc[-1] == 29999
    assert df["gyr_y"].iloc[0] == pytest.approx(np.deg2rad(55.376219390326014), rel=1e-15)


def test_gaitmap_events(shared):
    """stride_events_sample.csv: 57 rows (s_id 0-56), first left stride ic = 657 samples = 657/204.8 s."""
    e = tables.read_gaitmap_events(shared("gaitmap", "stride_events_sample.csv"))
    assert len(e) == 57 and list(e.columns[:8]) == ["s_id", "foot", "start", "end", "ic", "tc", "min_vel", "pre_ic"]
    assert e["ic"].iloc[0] == 657 and e["ic_s"].iloc[0] == pytest.approx(657 / 204.8)
    assert set(e["foot"]) == {"left", "right"}
    b = tables.read_gaitmap_events(shared("gaitmap", "stride_borders_sample.csv"))
    assert len(b) == 58 and "gsd_id_s" not in b.columns and b["end"].iloc[-1] == 7273


# ----------------------------------------------------------------------------- BiomecII
def test_biomec(shared):
    """BiomecII2018_gait_n.txt: 182 rows at 150 Hz; row 1 CA = (194.82722, 40.29632, -297.35703) mm (Y up)."""
    t = tables.read_biomec(shared("bmc", "BiomecII2018_gait_n.txt"))
    assert t.n_frames == 182 and t.point_rate == 150.0 and tuple(t.markers) == tables.BIOMEC_MARKERS
    np.testing.assert_allclose(t.markers["CA"][0], [0.19482722, 0.29735703, 0.04029632])
    fp = t.force_plates[0]
    assert np.max(fp.force[:, 2]) == pytest.approx(773.44)  # max Fy in the file
    loaded = np.abs(fp.force[:, 2]) >= 20.0
    np.testing.assert_allclose(fp.cop[loaded, 2], 0.0)  # COPy = 0 in the file: the plate surface
    assert np.max(np.abs(fp.free_moment[:, 2])) == pytest.approx(3.3596)  # max |My| 3359.6 N.mm
    # the lateral malleolus is on the right of the medial one (right leg)
    assert np.mean(t.markers["LM"][:, 1] - t.markers["MM"][:, 1]) < 0
    d = tables.read_biomec(shared("bmc", "BiomecII2018_gait_d.txt"))
    assert d.n_frames == 159


# ----------------------------------------------------------------------------- Bruijn CoP
def test_bruijn_cop(shared):
    """ExampleCoP.csv: 24684 rows, 200 Hz; row 1 ML 0.483560142347012 (+right), AP 0.725746651821027 m."""
    df = tables.read_bruijn_cop(shared("bruijn_gaitevents", "ExampleCoP.csv"))
    assert len(df) == 24684 and df.attrs["rate"] == 200.0
    assert df["cop_x"].iloc[0] == 0.725746651821027
    assert df["cop_y"].iloc[0] == -0.483560142347012
    assert df["time"].iloc[-1] == pytest.approx(24683 / 200.0)


# ----------------------------------------------------------------------------- D-Flow GRF
def test_vertical_grf_resampled(shared):
    """example_vertical_grf.csv: 5559 irregular stamps 534.133513-589.712359 s -> uniform 100 Hz, 5558 samples.

    The first sample equals the file's first row (235.311661 N); interpolation error is bounded by the
    file's own values (no overshoot beyond the data range).
    """
    df = tables.read_vertical_grf(shared("gaitanalysistoolkit", "example_vertical_grf.csv"))
    assert df.attrs["rate"] == 100.0 and df.attrs["resampled"] is True
    assert len(df) == 5558
    assert df["time"].iloc[0] == 534.133513 and df["fz"].iloc[0] == 235.311661
    np.testing.assert_allclose(np.diff(df["time"]), 0.01, atol=1e-9)
    assert df.attrs["original_step_min"] < 0.0090 and df.attrs["original_step_max"] > 0.0110
    assert -22.868259 <= df["fz"].min() and df["fz"].max() <= 1039.510986


def test_vertical_grf_gap(tmp_path):
    p = _write(tmp_path, "g.csv", "\n".join(f"{t:.3f},{700.0}" for t in [0, 0.01, 0.02, 0.5, 0.51]))
    with pytest.raises(InputError, match="time: gap of 0.48 s"):
        tables.read_vertical_grf(p)


# ----------------------------------------------------------------------------- gaitkit JSON
def test_gaitkit_json(shared):
    """example_healthy.json: 150 Hz, 374 frames; frame 0: left_hip_angle 97.2471 deg.

    Frame 0 left heel (-146.3274, 39.228, -142.2176) mm (X forward, Y up, Z right).

    Ground truth (file): left HS frames [13, 163, 177, 340], right HS [83, 246]; 163/177 are 0.093 s apart
    and must be flagged.
    """
    t = tables.read_gaitkit_json(shared("gaitkit", "example_healthy.json"))
    assert t.point_rate == 150.0 and t.n_frames == 374
    assert "left_shoulder" not in t.markers and len(t.markers) == 10
    np.testing.assert_allclose(t.markers["left_heel"][0], [-0.1463274, 0.1422176, 0.039228])
    assert t.model_outputs["LHipAngles"][0, 0] == pytest.approx(np.deg2rad(97.2471))
    assert np.all(np.isnan(t.model_outputs["LHipAngles"][:, 1:]))
    hs_left = [round(e.time * 150) for e in t.events_for("left", "Foot Strike")]
    assert hs_left == [13, 163, 177, 340]
    assert any("frames 163 and 177" in n for n in t.provenance["notes"])
    assert "TrunkAngles" not in t.model_outputs


def test_gaitkit_bad_json(tmp_path):
    with pytest.raises(InputError, match="invalid JSON"):
        tables.read_gaitkit_json(_write(tmp_path, "a.json", "{"))
    with pytest.raises(InputError, match="fps: missing"):
        tables.read_gaitkit_json(_write(tmp_path, "b.json", '{"angle_frames": []}'))
    frames = [{"frame_index": i, "left_hip_angle": "x", "landmark_positions": {}} for i in range(3)]
    import json
    with pytest.raises(InputError, match="left_hip_angle: 'x'; expected a finite number"):
        tables.read_gaitkit_json(_write(tmp_path, "c.json", json.dumps({"fps": 100, "angle_frames": frames})))


def test_gaitmap_and_biomec_bad_input(tmp_path):
    with pytest.raises(InputError, match="header"):
        tables.read_gaitmap_mocap(_write(tmp_path, "m.csv", ",A,A\n,x,y\n0,1,2\n1,1,2\n"))
    with pytest.raises(InputError, match="index: index column is not consecutive"):
        tables.read_gaitmap_mocap(_write(tmp_path, "m2.csv", ",A,A,A\n,x,y,z\n0,1,2,3\n2,1,2,3\n"))
    with pytest.raises(InputError, match="foot: line 2: foot 'middle'"):
        tables.read_gaitmap_events(_write(tmp_path, "e.csv", "s_id,foot,start,end\n0,middle,1,2\n"))
    with pytest.raises(InputError, match="start: line 2: 1.5; expected whole numbers"):
        tables.read_gaitmap_events(_write(tmp_path, "e2.csv", "s_id,foot,start,end\n0,left,1.5,2\n"))
    with pytest.raises(InputError, match="header"):
        tables.read_biomec(_write(tmp_path, "b.txt", "Time\tFHx\n0\t1\n"))
    with pytest.raises(InputError, match="third column is not all zeros"):
        tables.read_bruijn_cop(_write(tmp_path, "c.csv", "0.1,0.2,1\n0.1,0.2,0\n"))
    with pytest.raises(InputError, match="sampling rate 0.0 Hz"):
        tables.read_bruijn_cop(_write(tmp_path, "c2.csv", "0.1,0.2,0\n0.1,0.2,0\n"), rate=0.0)


# ----------------------------------------------------------------------------- corruption battery
BATTERY = [
    ("read_leg2d", "gaitanalysistoolkit", "leg2d_rawdata.txt"),
    ("read_winter", "bmc", "wn35b.txt"),
    ("read_gaitmap_mocap", "gaitmap", "mocap_sample.csv"),
    ("read_gaitmap_imu", "gaitmap", "imu_sample.csv"),
    ("read_gaitmap_events", "gaitmap", "stride_events_sample.csv"),
    ("read_biomec", "bmc", "BiomecII2018_gait_n.txt"),
    ("read_bruijn_cop", "bruijn_gaitevents", "ExampleCoP.csv"),
    ("read_vertical_grf", "gaitanalysistoolkit", "example_vertical_grf.csv"),
    ("read_gaitkit_json", "gaitkit", "example_healthy.json"),
]


@pytest.mark.parametrize("reader, dataset, file", BATTERY)
def test_corrupted_files_fail_cleanly(shared, tmp_path, reader, dataset, file):
    """Truncated copies (5 offsets), random bytes (header and body) and an empty file: InputError or a valid read.

    A corrupted numeric cell may still parse (e.g. one digit changed), so success is allowed; any
    exception other than InputError fails the test.
    """
    raw = shared(dataset, file).read_bytes()
    rng = np.random.default_rng(7)
    variants = [raw[: int(len(raw) * f)] for f in (0.0005, 0.01, 0.1, 0.5, 0.97)] + [b""]
    for k in range(6):
        b = bytearray(raw)
        pos = int(rng.integers(0, min(len(b), 400) if k % 2 else len(b)))
        b[pos: pos + 30] = rng.integers(0, 256, size=len(b[pos: pos + 30]), dtype=np.uint8).tobytes()
        variants.append(bytes(b))
    fn = getattr(tables, reader)
    for k, data in enumerate(variants):
        p = tmp_path / f"{k}_{file}"
        p.write_bytes(data)
        try:
            fn(p)
        except InputError as exc:
            assert exc.path == p


# ============================================================================ strict numbers (fuzz regressions)
def test_parse_number_known_answers():
    """parse_number: decimal text -> float / int; NaN, +-inf, |v| > MAX_ABS_VALUE, digit separators, hex,
    fractions where an integer is required and out-of-range values are InputErrors naming the field."""
    assert tables.parse_number("f", " 2.5 ", "x") == 2.5
    assert tables.parse_number("f", "300.0", "n", integer=True) == 300
    assert isinstance(tables.parse_number("f", "300", "n", integer=True), int)
    assert tables.parse_number("f", "-1e15", "x") == -1e15  # the limit itself is accepted
    for text in ("nan", "inf", "-Infinity", "1e400", "1.000001e15", "1_0", "0x1F", "", "abc"):
        with pytest.raises(InputError) as exc:
            tables.parse_number("f", text, "x")
        assert exc.value.field == "x"
    with pytest.raises(InputError, match="not a whole number"):
        tables.parse_number("f", "4.5", "n", integer=True)
    with pytest.raises(InputError, match="outside 1 .. 10"):
        tables.parse_number("f", "11", "n", lo=1, hi=10)


def test_check_plausible_and_whole_numbers():
    """check_plausible allows NaN (missing) but refuses +-inf / beyond MAX_ABS_VALUE with the file line;
    whole_numbers casts exact integers and refuses NaN, fractions, negatives and 1e23 (which astype(int64)
    turns into -9223372036854775808)."""
    tables.check_plausible("f", np.array([1.0, np.nan, -1e15]), "a")
    with pytest.raises(InputError, match="line 12: infinite"):
        tables.check_plausible("f", np.array([1.0, 2.0, np.inf]), "a", first_line=10)
    with pytest.raises(InputError, match="line 11: value 1e[+]300 is beyond"):
        tables.check_plausible("f", np.array([[1.0, 2.0], [3.0, 1e300]]), "a", first_line=10)
    out = tables.whole_numbers("f", np.array([0.0, 7.0, 1e15]), "i")
    assert out.dtype == np.int64 and out.tolist() == [0, 7, 10**15]
    for bad in (np.nan, 1.5, -1.0, 1e23):
        with pytest.raises(InputError, match="expected whole numbers"):
            tables.whole_numbers("f", np.array([1.0, bad]), "i", lines=[5, 6])


def test_gaitmap_events_huge_index_refused(tmp_path):
    """Regression (fuzz battery, seed 0, gaitmap_events case 2894): an index 99999999999999999999999 passed
    the whole-number check and astype(int64) overflowed; now refused at parse time, naming column and line."""
    p = _write(tmp_path, "e.csv", "s_id,foot,start,end\n0,left,10,20\n99999999999999999999999,right,30,40\n")
    with pytest.raises(InputError, match="s_id: line 3: value 1e[+]23 is beyond"):
        tables.read_gaitmap_events(p)


def test_vertical_grf_huge_force_refused(tmp_path):
    """Regression (fuzz battery, seed 0, dflow case 6): a finite Fz of 1e308 made np.interp return +-inf;
    now refused at parse time.  Fz up to MAX_ABS_VALUE still reads (and resamples finitely)."""
    rows = [f"{0.01 * i:.2f},{700.0 + i}" for i in range(20)]
    rows[5] = "0.05,1e308"
    with pytest.raises(InputError, match="fz: line 6: value 1e[+]308 is beyond"):
        tables.read_vertical_grf(_write(tmp_path, "g.csv", "\n".join(rows) + "\n"))
    rows[5] = f"0.05,{tables.MAX_ABS_VALUE:g}"
    df = tables.read_vertical_grf(_write(tmp_path, "g2.csv", "\n".join(rows) + "\n"))
    assert np.isfinite(df["fz"]).all() and df["fz"].max() == tables.MAX_ABS_VALUE
