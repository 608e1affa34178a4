"""Xsens MT Manager reader: real exports, alignment, orientation -> sagittal / ankle angles, bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gaitlab.errors import InputError
from gaitlab.io import xsens

OPENSENSE_MAP = {"tibia_r": "00B4227D", "tibia_l": "00B421ED", "calcn_r": "00B421EF", "calcn_l": "00B421E6"}
SEGMENT_OF = {v: k for k, v in OPENSENSE_MAP.items()}


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    z, o = np.zeros_like(a), np.ones_like(a)
    return np.stack([c, -s, z, s, c, z, z, z, o], -1).reshape(-1, 3, 3)


def _ry(a):
    c, s = np.cos(a), np.sin(a)
    z, o = np.zeros_like(a), np.ones_like(a)
    return np.stack([c, z, s, z, o, z, -s, z, c], -1).reshape(-1, 3, 3)


def _write_export(path: Path, counter, R, acc=None, rate=100.0):
    """Write an MT Manager-layout export (5 // lines, empty time columns, Acc, Mat)."""
    n = len(counter)
    acc = np.zeros((n, 3)) + [0, 0, 9.81] if acc is None else acc
    cols = ["PacketCounter", "SampleTimeFine", "UTC_Valid", "Acc_X", "Acc_Y", "Acc_Z"] + xsens.MAT_COLUMNS
    lines = ["// Start Time: Unknown", f"// Update Rate: {rate:.1f}Hz", "// Filter Profile: human (46.1)",
             "// Option Flags: AHS Disabled ICC Disabled ", "// Firmware Version: 4.0.2", "\t".join(cols)]
    for k in range(n):
        mat = [f"{R[k, i, j]:.6f}" for i in range(3) for j in range(3)]
        lines.append("\t".join([f"{counter[k]:05d}", "", ""] + [f"{a:.6f}" for a in acc[k]] + mat))
    path.write_text("\r\n".join(lines) + "\r\n")
    return path


# ------------------------------------------------------------------------------------ real files
def test_read_opensense_export(shared):
    """Facts read from the file itself: 5 header lines, 100 Hz, fw 4.0.2, 2505 rows, packets 472..2976."""
    p = shared("xsens_opensense", "MT_012005D6_009-001_00B4227D.txt")
    df = xsens.read_mtmanager(p)
    meta = df.attrs["xsens"]
    assert meta["rate"] == 100.0 and meta["firmware"] == "4.0.2" and meta["device_id"] == "00B4227D"
    assert meta["filter_profile"].startswith("human") and len(meta["header"]) == 5
    assert len(df) == 2505 and df["PacketCounter"].iloc[0] == 472 and df["PacketCounter"].iloc[-1] == 2976
    assert "UTC_Year" not in df and all(c in df for c in xsens.ACC_COLUMNS + xsens.MAT_COLUMNS)
    R = xsens.rotation_matrices(df)
    err = np.abs(np.einsum("nji,njk->nik", R, R) - np.eye(3)).max()
    assert err < 1e-4  # orthonormal to the 6 printed decimals
    assert abs(np.linalg.norm(df[xsens.ACC_COLUMNS].to_numpy()[:200], axis=1).mean() - 9.81) < 0.1


def test_read_ipol_export(shared):
    """xsens_ipol: one 'Acquisition frequency' line, Acc/Gyr/Mag, no orientation (MANIFEST)."""
    df = xsens.read_mtmanager(shared("xsens_ipol", "1-1_lf.txt"))
    assert df.attrs["xsens"]["rate"] == 100.0 and df.attrs["xsens"]["device_id"] is None
    assert all(c in df for c in xsens.GYR_COLUMNS + ["Mag_X"]) and df["PacketCounter"].iloc[0] == 0
    assert len(df) > 2500
    with pytest.raises(InputError, match="no orientation"):
        xsens.rotation_matrices(df)


def test_aligned_matrices_equal_opensense_quaternions(shared):
    """walking_orientations.sto holds the same orientations as quaternions (MANIFEST): after
    alignment on PacketCounter every row must match to the 6 printed decimals (tolerance 2e-6)."""
    sto = shared("opensim", "opensense/walking_orientations.sto")
    frames = xsens.read_mtmanager_dir(sto.parents[2] / "xsens_opensense", OPENSENSE_MAP)
    tab = pd.read_csv(sto, sep="\t", skiprows=5)
    for seg, df in frames.items():
        assert len(df) == len(tab) == 2432
        q = np.array([[float(v) for v in cell.split(",")] for cell in tab[f"{seg}_imu"]])
        assert np.abs(xsens.rotation_matrices(df) - xsens.quat_to_matrix(q)).max() < 2e-6


def test_sagittal_angles_match_opensense_orientations(shared):
    """Segment sagittal angles from the txt matrices and from the .sto quaternions agree (< 1e-5 rad)."""
    sto = shared("opensim", "opensense/walking_orientations.sto")
    frames = xsens.read_mtmanager_dir(sto.parents[2] / "xsens_opensense", OPENSENSE_MAP)
    tab = pd.read_csv(sto, sep="\t", skiprows=5)
    for seg in ("tibia_r", "tibia_l"):
        R = xsens.rotation_matrices(frames[seg])
        axes = xsens.segment_axes(R, 100.0)
        assert axes.ref_name == "+x"  # the MTw on the shank has its x axis along the tibia
        q = np.array([[float(v) for v in cell.split(",")] for cell in tab[f"{seg}_imu"]])
        a_txt = xsens.segment_sagittal_angle(R, axes)
        a_sto = xsens.segment_sagittal_angle(xsens.quat_to_matrix(q), axes)
        assert np.abs(a_txt - a_sto).max() < 1e-5
        # walking: the shank swings through tens of degrees about its flexion axis
        assert np.ptp(np.degrees(a_txt)) > 40


def test_bilateral_ankle_angles_are_gait_like(shared):
    """Reference check against normal gait (Winter 2009, ankle ~ -20..+15 deg, plantarflexion peak at
    toe-off larger than the dorsiflexion peak): tolerance -45..+30 deg for the extremes, |median| < 5 deg,
    neutral from the standing start (first ~5 s of the OpenSense trial)."""
    d = shared("xsens_opensense", "MT_012005D6_009-001_00B4227D.txt").parent
    t, angles, rate, info = xsens.bilateral_ankle_angles(d, OPENSENSE_MAP)
    assert rate == 100.0 and len(t) == 2432
    for side in ("left", "right"):
        a = np.degrees(angles[side])
        walk = a[700:]
        assert -45 < walk.min() < -10 and 8 < walk.max() < 30
        assert abs(np.median(walk)) < 5 and -walk.min() > walk.max()
        start, stop = info[side]["standing"]
        assert start < 400 and stop - start >= 100 and stop < 650
        assert info[side]["shank_axes"]["ml"][1] == "z" and info[side]["foot_axes"]["ml"][1] == "x"


# ---------------------------------------------------------------------------------- analytic cases
def test_segment_angle_analytic_under_turning():
    """R = Rz(heading) Ry(phi) M: the recovered angle is phi (forward tilt +), whatever the heading."""
    n = 500
    t = np.arange(n) / 100.0
    phi = 0.4 * np.sin(2 * np.pi * t)
    heading = np.linspace(0, np.pi, n)  # half a turn while walking
    # sensor mounted with x along the segment, z pointing to the subject's right (lateral, right leg)
    M = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])  # x->+Z(up), y->+X, z->-Y(right)
    R = _rz(heading) @ _ry(phi) @ M
    axes = xsens.SegmentAxes(ml=np.array([0, 0, -1.0]), ref=np.array([1.0, 0, 0]), ml_name="-z", ref_name="+x",
                             pca_angle=0.0)
    # Ry(+phi) turns +Z towards +X: the top tilts forward
    np.testing.assert_allclose(xsens.segment_sagittal_angle(R, axes), phi, atol=1e-12)
    auto = xsens.segment_axes(R, 100.0)
    assert auto.ref_name == "+x" and auto.ml_name[1] == "z"


def test_principal_axes_correct_a_misaligned_sensor_under_turning():
    """A shank sensor rotated 15 deg about its long axis (flexion axis 15 deg off the sensor z) on a segment
    flexing about one horizontal axis while the walker turns: the functional (principal, turning removed)
    axis recovers the flexion angle to 1e-6 rad; the nearest sensor axis does not (error > 0.005 rad)."""
    n = 600
    t = np.arange(n) / 100.0
    phi = 0.5 * np.sin(2 * np.pi * t) + 0.2 * np.sin(4 * np.pi * t + 0.3)
    heading = 0.7 * t
    M = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])  # as above: z -> right
    c, s_ = np.cos(np.radians(15)), np.sin(np.radians(15))
    mis = np.array([[1.0, 0, 0], [0, c, -s_], [0, s_, c]])  # about the sensor x (long) axis
    R = _rz(heading) @ _ry(phi) @ M @ mis
    snapped = xsens.segment_axes(R, 100.0)
    func = xsens.segment_axes(R, 100.0, principal=True)
    assert snapped.ml_name == func.ml_name and abs(np.degrees(func.pca_angle) - 15) < 0.1
    a_func = xsens.segment_sagittal_angle(R, func)
    a_snap = xsens.segment_sagittal_angle(R, snapped)
    sign = np.sign(np.corrcoef(a_func, phi)[0, 1])
    assert np.abs(sign * a_func - phi).max() < 1e-6
    assert np.abs(sign * a_snap - phi).max() > 0.005


def test_ankle_angle_analytic_with_standing_neutral():
    """Shank tilt phi_s, foot pitch phi_f (toe down +) -> ankle = phi_s - phi_f - neutral, neutral from
    the still first second."""
    rate, n = 100.0, 800
    t = np.arange(n) / rate
    walk = t > 1.5
    phi_s = np.where(walk, 0.5 * np.sin(2 * np.pi * (t - 1.5)), 0.0)
    phi_f = np.where(walk, 0.3 * np.sin(2 * np.pi * (t - 1.5) + 0.7), 0.0)
    heading = np.where(walk, 0.8 * (t - 1.5), 0.0)
    Ms = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
    mount_tilt = 0.3  # foot sensor pitched by 17 deg on the dorsum: removed by the neutral
    Mf = _ry(np.array([mount_tilt]))[0] @ np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]).T
    Rs = _rz(heading) @ _ry(phi_s) @ Ms
    Rf = _rz(heading) @ _ry(phi_f) @ Mf
    rng = np.random.default_rng(0)
    acc = np.where(walk[:, None], rng.normal(0, 2, (n, 3)), 0.0) + [0, 0, 9.81]
    # a symmetric sine leaves the swing-sign rule undecided: give the shank axes (ML = -z = left)
    sa = xsens.SegmentAxes(ml=np.array([0, 0, -1.0]), ref=np.array([1.0, 0, 0]), ml_name="-z", ref_name="+x",
                           pca_angle=0.0)
    ang, info = xsens.ankle_foot_angle(Rs, Rf, rate, shank_acc=acc, foot_acc=acc, shank_axes=sa)
    np.testing.assert_allclose(ang, phi_s - phi_f, atol=1e-9)
    assert info["standing"][0] == 0 and abs(info["standing"][1] - 150) <= 1
    assert info["foot_axes"]["ml"] == "+x" and info["foot_axes"]["ref"] == "-z"
    ang2, _ = xsens.ankle_foot_angle(Rs, Rf, rate, neutral=0.1, shank_axes=sa)
    np.testing.assert_allclose(ang2, ang + info["neutral"] - 0.1, atol=1e-9)


def test_unwrap_counter():
    c = np.array([65533, 65534, 65535, 0, 1, 3])
    np.testing.assert_array_equal(xsens.unwrap_counter(c), [65533, 65534, 65535, 65536, 65537, 65539])
    with pytest.raises(InputError, match="PacketCounter"):
        xsens.unwrap_counter(np.array([5, 6, 6, 7]))
    with pytest.raises(InputError, match="PacketCounter"):
        xsens.unwrap_counter(np.array([5, 9, 7]))


@settings(max_examples=200, deadline=None)
@given(start=st.integers(0, 65535), steps=st.lists(st.integers(1, 300), min_size=1, max_size=400))
def test_unwrap_counter_property(start, steps):
    """Any increasing packet sequence (gaps < 32768) written modulo 65536 unwraps to itself."""
    true = start + np.concatenate([[0], np.cumsum(steps)])
    np.testing.assert_array_equal(xsens.unwrap_counter(true % 65536), true)


def test_dir_alignment_wraparound_and_dropouts(tmp_path):
    """Three sensors with different starts/ends across the 65536 wrap, one dropped packet."""
    rate = 100.0
    base = np.arange(65500, 65500 + 200)  # crosses 65536
    R = np.repeat(np.eye(3)[None], 200, axis=0)
    a = base[5:]
    b = base[:190]
    c = np.delete(base[10:195], 50)  # packet 65560 dropped
    files = {}
    for dev, cnt in (("00B00001", a), ("00B00002", b), ("00B00003", c)):
        files[dev] = _write_export(tmp_path / f"MT_X_{dev}.txt", cnt % 65536, R[: len(cnt)], rate=rate)
    (tmp_path / "notes.txt").write_text("unrelated")
    out = xsens.read_mtmanager_dir(tmp_path, "shank_l = 00B00001\nfoot_l = 00b00002\nshank_r = 00B00003\n")
    assert set(out) == {"shank_l", "foot_l", "shank_r"}
    for df in out.values():
        assert df.index[0] == 65510 and df.index[-1] == 65689 and len(df) == 180
        np.testing.assert_allclose(df["time"].to_numpy(), np.arange(180) / rate)
    assert out["shank_r"].attrs["xsens"]["missing_packets"] == 1
    assert out["shank_r"]["PacketCounter"].isna().sum() == 1
    assert np.isnan(out["shank_r"].loc[65560, "Acc_X"])


# --------------------------------------------------------------------------------------- bad input
def test_sensor_map_parsing_and_errors(tmp_path):
    m = xsens.parse_sensor_map("# OpenSense\nshank_r = 00B4227D  # right tibia\n\nfoot_r=00b421ef\n")
    assert m == {"shank_r": "00B4227D", "foot_r": "00B421EF"}
    f = tmp_path / "map.txt"
    f.write_text("shank_l = 00B421ED\n")
    assert xsens.parse_sensor_map(f) == {"shank_l": "00B421ED"}
    assert xsens.parse_sensor_map(str(f)) == {"shank_l": "00B421ED"}
    for text, pat in [("shank_r 00B4227D\nx=y", "expected 'segment = DEVICEID'"),
                      ("shank_r = 00B4227", "8 hexadecimal"), ("shank_r = 00B4227D\nshank_r = 00B4227C", "twice"),
                      ("a = 00B4227D\nb = 00B4227D", "two segments"), ("# nothing\n=\n", "segment = DEVICEID")]:
        with pytest.raises(InputError, match=pat):
            xsens.parse_sensor_map(text)
    with pytest.raises(InputError, match="not found"):
        xsens.parse_sensor_map(tmp_path / "missing.map")


def test_unknown_sensor_id(tmp_path):
    _write_export(tmp_path / "MT_X_00B00001.txt", np.arange(10), np.repeat(np.eye(3)[None], 10, 0))
    with pytest.raises(InputError, match="no export here") as exc:
        xsens.read_mtmanager_dir(tmp_path, {"shank_r": "00B00001", "foot_r": "00B0FFFF"})
    assert "00B0FFFF" in str(exc.value)


def test_bad_exports(tmp_path):
    R = np.repeat(np.eye(3)[None], 4, 0)
    good = _write_export(tmp_path / "MT_X_00B00001.txt", np.arange(4), R).read_text()
    cases = {
        "nonnumeric": (good.replace("1.000000", "abc", 1), "non-numeric value 'abc' at line 7"),
        "norate": (good.replace("// Update Rate: 100.0Hz\n", ""), "no sampling rate"),
        "badrate": (good.replace("100.0Hz", "fastHz"), "positive frequency"),
        "nocounter": (good.replace("PacketCounter", "Counter"), "PacketCounter"),
        "mat": (good.replace("Mat[3][3]", "Other"), "incomplete rotation matrix"),
        "empty": ("\n".join(good.splitlines()[:6]), "no data rows"),
    }
    for name, (text, pat) in cases.items():
        p = tmp_path / f"{name}.txt"
        p.write_text(text)
        with pytest.raises(InputError, match=pat) as exc:
            xsens.read_mtmanager(p)
        assert str(p) in str(exc.value)
    binary = tmp_path / "bin.txt"
    binary.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(InputError, match="not a text file"):
        xsens.read_mtmanager(binary)
    with pytest.raises(InputError, match="no such file"):
        xsens.read_mtmanager(tmp_path / "absent.txt")
    noacc = tmp_path / "noacc.txt"
    noacc.write_text("// Update Rate: 100.0Hz\nPacketCounter\tStatus\n1\t0\n2\t0\n")
    with pytest.raises(InputError, match="no Acc/Gyr/Mat/Quat"):
        xsens.read_mtmanager(noacc)


def test_no_standing_period_is_a_clean_error():
    rng = np.random.default_rng(1)
    n = 300
    R = _ry(0.3 * np.sin(np.arange(n) / 10)) @ np.array([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
    acc = rng.normal(0, 3, (n, 3))
    with pytest.raises(InputError, match="no standing period"):
        xsens.ankle_foot_angle(R, R, 100.0, shank_acc=acc, foot_acc=acc, path="rec")


def test_ankle_angle_agrees_with_relative_rotation_method(shared):
    """Cross-method check on xsens_opensense: the sagittal-projection ankle angle vs the rotation of the foot
    relative to the shank (R_shank^T R_foot, change from the standing mean, component about the shank's
    flexion axis).  The two differ only through out-of-plane rotation: RMS difference < 3 deg (measured
    1.6 / 2.2 deg left / right) against a 40-50 deg range."""
    from scipy.spatial.transform import Rotation

    d = shared("xsens_opensense", "MT_012005D6_009-001_00B4227D.txt").parent
    frames = xsens.read_mtmanager_dir(d, OPENSENSE_MAP)
    for sh, ft in (("tibia_l", "calcn_l"), ("tibia_r", "calcn_r")):
        Rs, Rf = xsens.rotation_matrices(frames[sh]), xsens.rotation_matrices(frames[ft])
        ang, info = xsens.ankle_foot_angle(Rs, Rf, 100.0, shank_acc=frames[sh][xsens.ACC_COLUMNS].to_numpy(),
                                           foot_acc=frames[ft][xsens.ACC_COLUMNS].to_numpy())
        ml = xsens.segment_axes(Rs, 100.0).ml
        a, b = info["standing"]
        rel = np.einsum("nji,njk->nik", Rs, Rf)
        r0 = Rotation.from_matrix(rel[a:b]).mean().as_matrix()
        rotvec = Rotation.from_matrix(np.einsum("nij,kj->nik", rel, r0)).as_rotvec()
        other = -(rotvec @ ml)  # toe-up = rotation about the right (-ml) axis in the shank frame
        diff = np.degrees(ang - other)
        assert np.sqrt(np.mean(diff ** 2)) < 3.0 and np.degrees(np.ptp(ang)) > 35


@pytest.mark.parametrize("cell", ["Infinity", "-inf", "1e400", "1e300"])
def test_non_finite_or_huge_cells_are_input_errors(tmp_path, cell):
    """Regression (fuzz battery, seed 0, xsens case 1368): pandas parses 'Infinity' / '1e400' as +-inf and
    the reader returned them; now any +-inf or |value| > MAX_ABS_VALUE (1e15) cell is an InputError naming
    the column and the 1-based line (the first data row of this layout is line 7)."""
    R = np.repeat(np.eye(3)[None], 4, 0)
    good = _write_export(tmp_path / "MT_X_00B00001.txt", np.arange(4), R).read_text()
    lines = good.splitlines()
    cells = lines[7].split("\t")  # line 8: the second data row
    cells[3] = cell  # Acc_X
    lines[7] = "\t".join(cells)
    p = tmp_path / "bad.txt"
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError, match="line 8") as exc:
        xsens.read_mtmanager(p)
    assert exc.value.field == "Acc_X"


def test_empty_packet_counter_column_is_an_input_error(tmp_path):
    """Regression (fuzz battery, seed 0, xsens case 7892): header names swapped so 'PacketCounter' labels an
    empty column -- the column was dropped as empty and df['PacketCounter'] raised KeyError."""
    R = np.repeat(np.eye(3)[None], 4, 0)
    good = _write_export(tmp_path / "MT_X_00B00001.txt", np.arange(4), R).read_text()
    header = "PacketCounter\tSampleTimeFine\tUTC_Valid"
    assert header in good
    p = tmp_path / "swapped.txt"
    p.write_text(good.replace(header, "UTC_Valid\tSampleTimeFine\tPacketCounter", 1))
    with pytest.raises(InputError, match="PacketCounter column holds no values") as exc:
        xsens.read_mtmanager(p)
    assert exc.value.field == "PacketCounter"
