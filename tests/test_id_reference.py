"""gaitlab.id_reference: comparisons of the ID results with the lab's (joint centres, plate-wrench moments, PiG)."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from gaitlab.dynamics import FootLoad
from gaitlab.id_reference import (
    PIG_MOMENT_BARS,
    _lowpass_finite,
    centre_checks,
    centre_distances,
    mid_stance,
    pig_checks,
    plate_moment,
    sagittal,
)


def test_centre_distances_known_answer():
    """Model hip point vs each side's HJC, knee vs KJC: sagittal distances after the progression rotation."""
    n = 50
    R = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # walking along +Y -> +X
    knee_lab = np.column_stack([np.zeros(n), np.linspace(0, 1, n), np.full(n, 0.5)])
    model = {"pelvis": sagittal(knee_lab + [0, 0, 0.4], R), "l_knee": sagittal(knee_lab, R) + [0.0036, 0.0048]}
    lab = {"l_knee": ("LKJC", knee_lab), "l_hip": ("LHJC", knee_lab + [0.08, 0.0, 0.4])}
    v = centre_distances(model, lab, R, slice(None))
    assert v["l_knee"]["median_mm"] == pytest.approx(6.0) and v["l_knee"]["dx_median_mm"] == pytest.approx(3.6)
    assert v["l_hip"]["median_mm"] == pytest.approx(0.0, abs=1e-9)  # lateral (lab x -> sagittal y) offset only
    checks = centre_checks(v)
    med = [c for c in checks if "median" in c["name"]]
    assert [c["pass"] for c in med] == [False, True]  # knee 6 mm > 5 mm; hip 0 mm
    assert all(c["tolerance"] is None and c["pass"] is None for c in checks if "95th" in c["name"])


def test_plate_moment_signs():
    """A vertical load 0.1 m in front of the ankle is an external dorsiflexing moment: the internal ankle moment
    (plantarflexor +) is +F * 0.1.  In front of the knee it extends the knee externally: internal knee moment
    flexor, -F * 0.1 (extensor +)."""
    F, n = 700.0, 3
    load = FootLoad.from_cop(np.tile([0.0, F], (n, 1)), np.tile([0.6, 0.0], (n, 1)))
    np.testing.assert_allclose(plate_moment(load, np.tile([0.5, 0.08], (n, 1)), "ankle"), F * 0.1)
    np.testing.assert_allclose(plate_moment(load, np.tile([0.5, 0.5], (n, 1)), "knee"), -F * 0.1)


def test_mid_stance_and_lowpass_finite():
    sel = mid_stance([{"side": "left", "start": 10, "stop": 20}, {"side": "right", "start": 0, "stop": 5}], "left", 30)
    assert np.flatnonzero(sel).tolist() == list(range(13, 17))
    x = np.sin(np.linspace(0, 6, 100))
    x[40:45] = np.nan
    y = _lowpass_finite(x, 100.0, 6.0)
    assert np.isnan(y[40:45]).all() and np.isfinite(y[:40]).all() and np.isfinite(y[45:]).all()


def test_pig_checks_bars_and_names():
    v = {"l_ankle": {"pig_output": "LAnkleMoment", "frames": 40, "stance": "x", "pig_cutoff_hz": 11.3,
                     "r_filtered": 0.98, "rms_filtered_Nm_kg": 0.11, "ceiling_rms_Nm_kg": 0.02},
         "r_knee": {"pig_output": "RKneeMoment", "frames": 40, "stance": "x", "pig_cutoff_hz": 11.3,
                    "r_filtered": 0.91, "rms_filtered_Nm_kg": 0.19}}
    c = {x["name"]: x for x in pig_checks(v)}
    a = c["Plug-in Gait left ankle moment RMS (PiG stance, PiG low-passed at gaitlab's cutoff)"]
    assert a["tolerance"] == PIG_MOMENT_BARS["ankle"][1] and a["pass"] is False and a["ceiling_rms_Nm_kg"] == 0.02
    assert c["Plug-in Gait left ankle moment r (PiG stance, PiG low-passed at gaitlab's cutoff)"]["pass"] is True
    assert c["Plug-in Gait right knee moment RMS (PiG stance, PiG low-passed at gaitlab's cutoff)"]["pass"] is True
    assert "11.30 Hz" in a["source"]


def test_stage_writes_centres_on_the_lab_centres(shared, tmp_path):
    """``gaitlab id --centres --figures`` on PiG_Motion3_FF (Plug-in Gait, recorded widths, zero rotation offsets):
    centres.csv holds the model's joint centres; the knee / ankle checks against the file's LFEO/LTIO/RFEO/RTIO
    pass (measured < 0.03 mm median), the hips 4.6 mm (the model's one hip point vs each side's LFEP / RFEP); the static
    cross-check and centres.png are written."""
    from gaitlab.stages.id import run

    out = tmp_path / "pig"
    res = run(shared("btkdata", "PiG/PiG_Motion3_FF.c3d"), out, centres=True, figures=True)
    df = pd.read_csv(out / "centres.csv")
    for s in "lr":
        for j in ("hip", "knee", "ankle"):
            assert {f"{s}_{j}_x", f"{s}_{j}_z", f"{s}_{j}_lab_x", f"{s}_{j}_lab_y", f"{s}_{j}_lab_z"} <= set(df.columns)
    joints = pd.read_csv(out / "joints.csv")
    np.testing.assert_array_equal(df["time"], joints["time"])
    saved = json.loads((out / "results.json").read_text())["validation"]["joint_centres"]
    assert saved["l_knee"]["virtual"] == "LFEO" and saved["l_knee"]["median_mm"] < 0.1
    checks = {c["name"]: c for c in res["checks"]}
    for side in ("left", "right"):
        for j in ("hip", "knee", "ankle"):
            c = checks[f"joint centre distance {side} {j} (sagittal, median, model vs the lab's)"]
            assert c["pass"] is True, c
    assert any(c["name"].startswith("static cross-check") for c in res["checks"])
    assert (out / "centres.png").is_file() and any(f["file"] == "centres.png" for f in res["figures"])


def _grf_trial(mass_kg: float):
    """A trial whose plate force is ``mass_kg`` x Plug-in Gait's normalised GRF (N/kg) on 40 loaded frames."""
    from types import SimpleNamespace

    g = np.zeros((40, 3))
    g[:, 2] = 25.0 + np.linspace(0.0, 2.0, 40)  # N/kg: plate force > 300 N (loaded) for every mass tested
    plate = SimpleNamespace(force=mass_kg * g)
    return SimpleNamespace(model_outputs={"LGroundReactionForce": g}, model_units={"LGroundReactionForce": "N/kg"},
                           force_plates=[plate], plates_at_point_rate=lambda: [plate])


@pytest.mark.parametrize("mass, expected", [(67.0, 67.0), (25.0, 25.0), (15.0, None), (20.0, None), (10.0, None),
                                            (300.0, None)])
def test_pig_body_mass_bounds(mass, expected):
    """Review 2 #15: an inferred mass must lie in (20, 300) kg, PIG_INFERRED_MASS_RANGE_KG, as before the constants
    refactor (aedcb4b accepted 10-20 kg, and 300): a 15 kg ratio (a bad ratio, not a walker) is refused."""
    from gaitlab.id_reference import PIG_INFERRED_MASS_RANGE_KG, pig_body_mass

    assert PIG_INFERRED_MASS_RANGE_KG == (20.0, 300.0)
    got = pig_body_mass(_grf_trial(mass))
    assert got == (pytest.approx(expected) if expected is not None else None)


def test_compute_has_no_dead_parameter():
    """Review 2 #17: dynamics.compute takes only what the computation uses (preset_name, documented as unused, gone);
    the preset is ``pre`` itself."""
    import inspect

    from gaitlab.dynamics import compute

    assert list(inspect.signature(compute).parameters) == ["trial", "pre", "cutoff", "body_mass", "src"]
