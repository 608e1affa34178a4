"""Direct tests with known answers of the helpers the stages' method code moved into (issue 15):
:mod:`gaitlab.trial_checks`, :mod:`gaitlab.prosthesis.checks`, :mod:`gaitlab.prosthesis.hmi`,
:mod:`gaitlab.stability.tables`, :mod:`gaitlab.io.echo_recordings` and :mod:`gaitlab.echo_settings`.
The stages' end-to-end outputs are covered by the stage tests and tests/test_snapshots.py."""

from __future__ import annotations

import numpy as np
import pytest

from gaitlab import echo_settings, trial_checks
from gaitlab.errors import InputError
from gaitlab.events import CONTACT_THRESHOLD_N
from gaitlab.io.echo_recordings import recording_paths
from gaitlab.prosthesis import checks as pc
from gaitlab.prosthesis.hmi import stance_mask
from gaitlab.stability.tables import compare_conditions
from gaitlab.trial import ForcePlate, Subject, Trial


def _plate(fz: np.ndarray, cop_x: float = 0.2, name: str = "FP1") -> ForcePlate:
    n = fz.size
    force = np.zeros((n, 3))
    force[:, 2] = fz
    cop = np.full((n, 3), np.nan)
    cop[fz > CONTACT_THRESHOLD_N] = [cop_x, 0.2, 0.0]
    corners = np.array([[0, 0, 0], [0.4, 0, 0], [0.4, 0.6, 0], [0, 0.6, 0]], dtype=float)
    return ForcePlate(force=force, cop=cop, free_moment=np.zeros((n, 3)), corners=corners, rate=1000.0, name=name)


def _trial(plates: list[ForcePlate], mass: float | None = 70.0) -> Trial:
    return Trial(point_rate=100.0, markers={}, force_plates=plates, subject=Subject(mass=mass),
                 provenance={"source": "synthetic"})


def test_loaded_threshold_is_the_contact_threshold():
    """A plate counts as loaded above the contact threshold (20 N), not at it."""
    assert CONTACT_THRESHOLD_N == 20.0
    at, above = np.full(500, CONTACT_THRESHOLD_N), np.full(500, CONTACT_THRESHOLD_N + 1.0)
    w_at = trial_checks.plate_load_warnings(_trial([_plate(above), _plate(at, name="FP2")], mass=None))
    assert "FP2 never loaded" in " ".join(w_at)
    w_above = trial_checks.plate_load_warnings(_trial([_plate(above, name="FP1")], mass=None))
    assert not any("FP1" in w for w in w_above)


def test_plate_load_warnings_known_answers():
    step = np.r_[np.zeros(100), np.full(300, 70.0 * 9.81 * 1.1), np.zeros(100)]  # 1.1 body weights
    assert trial_checks.plate_load_warnings(_trial([_plate(step)])) == []
    idle = np.full(500, 5.0)
    w = trial_checks.plate_load_warnings(_trial([_plate(step), _plate(idle, name="FP2")]))
    assert w == ["force plate FP2 never loaded: peak vertical force 5 N <= 20 N"]
    w = trial_checks.plate_load_warnings(_trial([_plate(idle)]))
    assert len(w) == 2 and w[1].startswith("no force plate is ever loaded")
    light = np.r_[np.zeros(100), np.full(300, 70.0 * 9.81 * 0.3), np.zeros(100)]  # 0.3 body weights
    (msg,) = trial_checks.plate_load_warnings(_trial([_plate(light)]))
    assert "at most 0.30 body weights (70 kg)" in msg
    assert trial_checks.plate_load_warnings(_trial([_plate(light)], mass=None)) == []  # mass unknown: no bw check


def test_plate_checks_sign_and_cop():
    step = np.r_[np.zeros(100), np.full(300, 700.0), np.zeros(100)]
    sign, cop = trial_checks.plate_checks(_trial([_plate(step)]))
    assert sign["measured"] == 700.0 and sign["pass"] is True
    assert cop["measured"] == 1.0 and cop["pass"] is True
    (sign,) = trial_checks.plate_checks(_trial([_plate(-step)]))  # no loaded COP: the sign check only
    assert sign["pass"] is False and sign["measured"] == -700.0
    _, cop = trial_checks.plate_checks(_trial([_plate(step, cop_x=0.5)]))  # 0.1 m outside the 0.4 m plate
    assert cop["measured"] == 0.0 and cop["pass"] is False


def test_gap_warnings_and_subject_value():
    gaps = {"A": {"count": 0, "longest": 0}, "B": {"count": 1, "longest": 11}, "C": {"count": 1, "longest": 10},
            "D": {"count": 1, "longest": 200}}
    assert trial_checks.gap_warnings(gaps, 200, 100.0) == [
        "marker B: longest gap 11 frames (0.11 s) > 0.1 s", "marker D is missing in every frame"]
    assert trial_checks.subject_value(None, (1.0, 500.0), "mass", "kg") is None
    assert trial_checks.subject_value("72.5", (1.0, 500.0), "mass", "kg") == 72.5
    with pytest.raises(InputError, match="expected 1-500 kg"):
        trial_checks.subject_value(700, (1.0, 500.0), "mass", "kg")
    with pytest.raises(InputError, match="expected a number"):
        trial_checks.subject_value("heavy", (1.0, 500.0), "mass", "kg")


def test_check_relative_and_absolute():
    c = pc.check("x", 1.05, 1.0, "N", 0.1, "src")
    assert c["pass"] is True and c["tolerance"] == "10 %"
    assert pc.check("x", 1.2, 1.0, "N", 0.1, "src")["pass"] is False
    c = pc.check("y", 19.0, 15.0, "%", 5.0, "src", relative=False)
    assert c["pass"] is True and c["tolerance"] == "5 %"
    assert pc.check("y", 21.0, 15.0, "%", 5.0, "src", relative=False)["pass"] is False


def test_admittance_warnings_and_checks():
    assert pc.admittance_warnings(175, []) == []
    w = pc.admittance_warnings(3, ["K_d = 1 N·m/deg"])
    assert w[0] == "admittance: quasi-stiffness over 3 cycles (paper: 175 steps)" and "K_d = 1 N·m/deg" in w[1]
    tracking, published = pc.admittance_checks(2.0, 2.1, 2.25)
    assert tracking["pass"] is False and published["pass"] is True  # 12.5 % off K_d, 7.1 % off the paper's
    assert tracking["measured"] == published["measured"] == 2.25


def test_stance_mask():
    t = np.arange(10) * 0.1
    m = stance_mask(t, [(0.1, 0.3, 0.5), (0.6, 0.8, 1.0)])
    assert m.tolist() == [False, True, True, False, False, False, True, True, False, False]


def test_compare_conditions():
    sa = {"ml": np.array([1.0, 2.0, 3.0]), "ap": np.array([]), "only_a": np.array([1.0])}
    sb = {"ml": np.array([4.0, 5.0, 6.0]), "ap": np.array([1.0]), "only_b": np.array([2.0])}
    tests, rows, warnings = compare_conditions(sa, sb, 0.01)
    assert list(tests) == ["ml"] and rows[0]["measure"] == "ml"
    assert tests["ml"]["u"] == 0.0  # every a below every b
    assert warnings == ["ap: no finite values in one condition; not tested",
                        "only_a: present in only one condition; not tested",
                        "only_b: present in only one condition; not tested"]


def test_recording_paths(tmp_path):
    (tmp_path / "b.mot").write_text("x")
    (tmp_path / "a.sto").write_text("x")
    (tmp_path / "notes.txt").write_text("x")
    assert [p.name for p in recording_paths(tmp_path)] == ["a.sto", "b.mot"]
    assert recording_paths([tmp_path / "b.mot"]) == [tmp_path / "b.mot"]
    (tmp_path / "trial").mkdir()
    (tmp_path / "trial" / "trial.json").write_text("{}")
    assert recording_paths(tmp_path / "trial") == [tmp_path / "trial"]
    with pytest.raises(InputError, match="no recordings"):
        recording_paths([])


def test_run_options_split_off_the_extra_analyses():
    opts = {"window_sweep": [30, 40], "learning_curve": [0.5], "evaluate_on": "x", "seed": 1}
    assert echo_settings.run_options(opts) == ((30, 40), (0.5,), "x")
    assert opts == {"seed": 1}
    with pytest.raises(InputError, match="unknown echo options"):
        echo_settings.run_options({"windw": 3})
    with pytest.raises(InputError, match="window lengths >= 2"):
        echo_settings.run_options({"window_sweep": [1]})
    with pytest.raises(InputError, match="ensemble"):
        echo_settings.stage_config(None, None, None, None, None, None, None, 0.7, {"ensemble": 21})
