"""Reference-table readers (gaitlab.io.tables) on the real files, plus bad-input cases.

Expected values below were read off the files by hand (first data rows, row counts) or
follow from the file's documented layout; each test says which.
"""

from __future__ import annotations

import numpy as np
import pytest

from gaitlab.errors import InputError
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
    assert np.all(np.abs(fp.force[loaded, 2]) >= tables.COP_THRESHOLD_N)
    assert not np.any(np.isfinite(fp.cop[np.abs(fp.force[:, 2]) < tables.COP_THRESHOLD_N]))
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
