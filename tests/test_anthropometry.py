"""Winter / Dempster segment table and its scaling to a subject."""

from __future__ import annotations

import numpy as np
import pytest

from gaitlab.errors import InputError
from gaitlab.model.anthropometry import WINTER_SEGMENTS, leg_mass_fraction, segment_parameters

LENGTHS = {"hat": 0.80, "thigh": 0.42, "shank": 0.43, "foot": 0.20}


def test_table_matches_bmc_file(shared):
    """Reference: demotu/BMC ``data/BSP_DempsterWinter.txt`` (Winter 2009 Table 4.1).

    Tolerance: exact to the 3-4 decimals printed in the file.  Row names in the file: HAT,
    Thigh, Leg (= shank), Foot; columns Mass, CM prox, Rg CM.
    """
    path = shared("bmc", "BSP_DempsterWinter.txt")
    rows = {}
    for line in path.read_text().splitlines()[1:]:
        parts = line.split("\t")
        if len(parts) >= 6:
            rows[parts[0].strip().lower()] = (float(parts[2]), float(parts[3]), float(parts[5]))
    for ours, theirs in (("hat", "hat"), ("thigh", "thigh"), ("shank", "leg"), ("foot", "foot")):
        row = WINTER_SEGMENTS[ours]
        assert (row.mass, row.com, row.gyration) == pytest.approx(rows[theirs], abs=1e-9), ours


def test_fractions_make_a_whole_body():
    """HAT + 2 legs = the whole body in Winter's table (0.678 + 2 * 0.161)."""
    assert leg_mass_fraction() == pytest.approx(1.0, abs=1e-12)


def test_scaling_known_values():
    p = segment_parameters(70.0, LENGTHS)
    assert p.thigh.mass == pytest.approx(7.0)
    assert p.thigh.com.tolist() == pytest.approx([0.0, -0.433 * 0.42])
    assert p.thigh.inertia == pytest.approx(7.0 * (0.323 * 0.42) ** 2)
    assert p.hat.com.tolist() == pytest.approx([0.0, 0.626 * 0.80])
    assert p.foot.com.tolist() == pytest.approx([0.5 * 0.20, 0.0])
    assert p.model_mass == pytest.approx(70.0)
    q = segment_parameters(70.0, LENGTHS, foot_com=(0.05, -0.03))
    assert q.foot.com.tolist() == [0.05, -0.03]


def test_side_override_and_copy_semantics():
    p = segment_parameters(70.0, LENGTHS)
    heavier = p.with_segment("left", "shank", p.shank.__class__(mass=p.shank.mass + 0.5, length=p.shank.length,
                                                                 com=p.shank.com, inertia=0.139))
    assert heavier.segment("left", "shank").mass == pytest.approx(p.shank.mass + 0.5)
    assert heavier.segment("right", "shank").mass == pytest.approx(p.shank.mass)
    assert p.segment("left", "shank").mass == pytest.approx(p.shank.mass)  # original untouched
    assert heavier.model_mass == pytest.approx(70.5)


@pytest.mark.parametrize("mass", [0.0, -5.0, float("nan"), 1e4])
def test_bad_mass(mass):
    with pytest.raises(InputError, match="mass"):
        segment_parameters(mass, LENGTHS, path="subject.json")


@pytest.mark.parametrize("length", [0.0, float("nan"), 5.0])
def test_bad_length(length):
    with pytest.raises(InputError, match="thigh"):
        segment_parameters(70.0, LENGTHS | {"thigh": length})


def test_missing_length():
    with pytest.raises(InputError, match="no length for segment 'foot'"):
        segment_parameters(70.0, {k: v for k, v in LENGTHS.items() if k != "foot"})


def test_inertia_scales_with_mass_and_length_squared():
    a = segment_parameters(50.0, LENGTHS)
    b = segment_parameters(100.0, {k: 2 * v for k, v in LENGTHS.items()})
    for name in ("hat", "thigh", "shank", "foot"):
        assert getattr(b, name).inertia == pytest.approx(8 * getattr(a, name).inertia)
        assert np.allclose(getattr(b, name).com, 2 * getattr(a, name).com)
