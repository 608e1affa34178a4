"""Cortex reader (gaitlab.io.cortex) on bmc/walk1.trc + walk1.forces, plus bad-input cases.

Header facts (150 Hz, 364 frames, 28 markers, mm; 7 plates, 450 Hz, 1092 samples) and the first
row were read off the files by hand.
"""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from gaitlab.errors import InputError
from gaitlab.io.cortex import read_cortex, read_forces
from gaitlab.io.opensim import _side_pairs


@pytest.fixture
def walk(shared):
    return read_cortex(shared("bmc", "walk1.trc"), shared("bmc", "walk1.forces"))


def test_cortex_layout(walk):
    """Point rate 150 Hz, 364 frames, 28 markers; 7 plates at 450 Hz with 3 x 364 = 1092 samples."""
    assert (walk.point_rate, walk.n_frames, len(walk.markers)) == (150.0, 364, 28)
    assert walk.analog_rate == 450.0
    assert [fp.name for fp in walk.force_plates] == [f"FP{k}" for k in range(1, 8)]
    assert all(fp.force.shape == (1092, 3) and fp.rate == 450.0 for fp in walk.force_plates)
    assert walk.provenance["format"] == "cortex"


def test_cortex_mirrored_frame(walk):
    """The file frame is mirrored w.r.t. its labels: after reading, every R/L pair has R at lower Y (right).

    First row of walk1.trc: R.ASIS = (-148.01762, 1039.82568, -479.70297) mm -> gaitlab (x, z, y) in m.
    """
    np.testing.assert_allclose(walk.markers["R.ASIS"][0], [-0.14801762, -0.47970297, 1.03982568], atol=1e-12)
    assert np.linalg.det(walk.lab_rotation) == pytest.approx(-1.0)
    assert any("mirrored" in n for n in walk.provenance["notes"])
    pairs = _side_pairs(list(walk.markers))
    assert len(pairs) == 14  # every R.* marker has an L.* partner
    for r, left in pairs:
        assert np.nanmean(walk.markers[r][:, 1] - walk.markers[left][:, 1]) < 0, (r, left)
    # lateral markers lateral to medial ones on both legs
    assert np.nanmean(walk.markers["R.Knee"][:, 1] - walk.markers["R.Knee.Medial"][:, 1]) < 0
    assert np.nanmean(walk.markers["L.Knee"][:, 1] - walk.markers["L.Knee.Medial"][:, 1]) > 0
    # walking forward along +X, vertical Z
    assert walk.markers["R.ASIS"][-1, 0] - walk.markers["R.ASIS"][0, 0] > 2.5
    assert 0.9 < np.nanmean(walk.markers["R.ASIS"][:, 2]) < 1.2


def test_cortex_force_plates(walk):
    """Plates 3-6 are stepped on (peak FY 836.15, 816.02, 802.34, 850.84 N in the file); 1, 2, 7 never loaded."""
    peaks = [float(np.max(fp.force[:, 2])) for fp in walk.force_plates]
    np.testing.assert_allclose(peaks[2:6], [836.15, 816.02, 802.34, 850.84])
    assert peaks[0] == peaks[1] == peaks[6] == 0.0
    assert any("FP1, FP2, FP7" in n for n in walk.provenance["notes"])
    for fp in walk.force_plates:
        loaded = np.abs(fp.force[:, 2]) >= 20.0
        assert np.all(np.isnan(fp.cop[~loaded])) and np.all(np.isfinite(fp.cop[loaded]))
        np.testing.assert_array_equal(fp.free_moment[:, :2], 0.0)
        if loaded.any():
            np.testing.assert_allclose(fp.cop[loaded, 2], 0.0, atol=1e-12)  # COP on the floor


def test_cortex_cop_under_a_foot(walk):
    """Every COP sample with Fz >= 100 N lies within 8 cm of a foot's heel-forefoot line (measured max 5.1 cm).

    Checks that markers and forces went through the same (mirrored) transform: with the forces
    left unmirrored the COP would sit ~0.6 m to the side of the feet.
    """
    feet = {s: (walk.markers[f"{s}.Heel"], walk.markers[f"{s}.MT5"], walk.markers[f"{s}.MT1"]) for s in "RL"}
    worst = 0.0
    for fp in walk.force_plates[2:6]:
        idx = np.flatnonzero(np.abs(fp.force[:, 2]) >= 100.0)
        for i in idx[::3]:
            c = fp.cop[i, :2]
            j = min(i // 3, walk.n_frames - 1)
            d = []
            for heel, mt5, mt1 in feet.values():
                a, b = heel[j, :2], 0.5 * (mt5[j, :2] + mt1[j, :2])
                u = np.clip(np.dot(c - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
                d.append(np.linalg.norm(c - (a + u * (b - a))))
            worst = max(worst, min(d))
    assert worst < 0.08


def test_cortex_without_forces(shared, tmp_path):
    """A .trc with no sibling .forces reads as markers only, with a note."""
    trc = tmp_path / "walk1.trc"
    shutil.copyfile(shared("bmc", "walk1.trc"), trc)
    t = read_cortex(trc)
    assert t.force_plates == [] and len(t.markers) == 28
    assert any("no .forces" in n for n in t.provenance["notes"])


FORCES_HEAD = "[Force Data]\nNumberOfForcePlates={np}\nSampleRate={rate}\nNumberOfSamples={n}\n"


def _forces(tmp_path, n_plates=1, rate="450.0", n=3, rows=None, labels=None):
    labels = labels or ["#Sample"] + [f"{f}{j}" for j in range(1, n_plates + 1)
                                      for f in ("FX", "FY", "FZ", "X", "Y", "Z", "MZ")]
    if rows is None:
        rows = ["\t".join([str(i + 1)] + ["1.0", "700.0", "2.0", "100.0", "0.0", "50.0", "5.0"] * n_plates)
                for i in range(n)]
    p = tmp_path / "x.forces"
    p.write_text(FORCES_HEAD.format(np=n_plates, rate=rate, n=n) + "\t".join(labels) + "\n" + "\n".join(rows) + "\n")
    return p


def test_read_forces_synthetic(tmp_path):
    rate, data = read_forces(_forces(tmp_path, n_plates=2))
    assert rate == 450.0 and data.shape == (3, 2, 7)
    np.testing.assert_array_equal(data[0, 1], [1.0, 700.0, 2.0, 100.0, 0.0, 50.0, 5.0])


@pytest.mark.parametrize("kw, match", [
    ({"rate": "-1"}, "SampleRate: sampling rate -1.0 Hz"),
    ({"n": 3, "rows": ["1\t1\t2\t3\t4\t5\t6\t7"]}, "NumberOfSamples: 1 data rows but NumberOfSamples = 3"),
    ({"labels": ["#Sample", "FX1", "FY1", "FZ1"]}, "columns: 3 plate columns; expected 7"),
    ({"rows": ["1\t1\t2\t3\t4\t5\t6\t7", "2\t1\t2\tx\t4\t5\t6\t7", "3\t1\t2\t3\t4\t5\t6\t7"]},
     "FZ1: line 7: cell 'x' is not a number"),
    ({"rows": ["1\t1\t2\t3\t4\t5\t6\t7", "3\t1\t2\t3\t4\t5\t6\t7", "4\t1\t2\t3\t4\t5\t6\t7"]},
     "#Sample: sample numbers are not consecutive"),
])
def test_read_forces_bad_input(tmp_path, kw, match):
    with pytest.raises(InputError, match=match):
        read_forces(_forces(tmp_path, **kw))


def test_read_forces_bad_header(tmp_path):
    p = tmp_path / "y.forces"
    p.write_text("hello\n")
    with pytest.raises(InputError, match="expected '\\[Force Data\\]'"):
        read_forces(p)
    p.write_text("[Force Data]\nSampleRate=450\n#Sample\tFX1\n")
    with pytest.raises(InputError, match="NumberOfForcePlates: missing"):
        read_forces(p)


def test_cortex_sample_count_mismatch(shared, tmp_path):
    """A .forces file that is not the same capture length as the .trc is refused."""
    with pytest.raises(InputError, match="NumberOfSamples: 3 samples at 450.0 Hz but the .trc has 364 frames"):
        read_cortex(shared("bmc", "walk1.trc"), _forces(tmp_path))


def test_corrupted_forces_fail_cleanly(shared, tmp_path):
    """Truncated / randomly overwritten copies of walk1.forces: InputError naming the file, or a valid read."""
    raw = shared("bmc", "walk1.forces").read_bytes()
    rng = np.random.default_rng(5)
    variants = [raw[: int(len(raw) * f)] for f in (0.0005, 0.01, 0.1, 0.5, 0.97)] + [b""]
    for k in range(6):
        b = bytearray(raw)
        pos = int(rng.integers(0, min(len(b), 300) if k % 2 else len(b)))
        b[pos: pos + 30] = rng.integers(0, 256, size=len(b[pos: pos + 30]), dtype=np.uint8).tobytes()
        variants.append(bytes(b))
    for k, data in enumerate(variants):
        p = tmp_path / f"{k}.forces"
        p.write_bytes(data)
        try:
            read_cortex(shared("bmc", "walk1.trc"), p)
        except InputError as exc:
            assert exc.path == p
