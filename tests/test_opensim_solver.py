"""gaitlab's OpenSim route against OpenSim's own InverseDynamicsSolver run live (issue 3 §6b, §9).

Skipped when the ``opensim`` package is not importable (``pip install .[bench]``) or the
gait10dof18musc files are not in ``GAITLAB_DATA``.
"""

from __future__ import annotations

import numpy as np
import pytest

from bench.bench_opensim import FILES, FOLDER, JOINT_COORDINATES, OpenSimSolverID
from gaitlab.opensim_id import REFERENCE_RMS_TOLERANCE_NM, run_opensim_id

pytest.importorskip("opensim", reason="opensim not installed (pip install .[bench]); OpenSim's solver not run")


@pytest.fixture
def files(shared):
    return {k: shared("opensim", FOLDER + v) for k, v in FILES.items()}


def test_matches_opensim_solver_live(files):
    """Expected: OpenSim's ``InverseDynamicsSolver`` (the ``opensim`` package, this run), set up as
    ``InverseDynamicsTool`` sets it up (bench.bench_opensim.OpenSimSolverID): subject01.osim with
    muscles excluded, subject01_walk_IK.mot filtered at 6 Hz (pad, lowpassIIR, quintic GCV splines),
    the GRF applied as subject01_walk_grf.xml says, 0–2.5 s — the setup of walk_Setup_ID.xml — solved
    at the .mot's 151 frame times.  Tolerance: RMS ≤ 1 N·m for the hip, knee and ankle generalized
    forces on both sides (issue 3 §6b target, ``REFERENCE_RMS_TOLERANCE_NM``); the other generalized
    forces (pelvis residuals, lumbar) ≤ 1 N·m / N too.  Measured: ≤ 2e-4 N·m RMS, ≤ 4e-4 N·m max."""
    from gaitlab.io.osim import read_id_setup

    setup = read_id_setup(files["setup"])
    assert setup.time_range == (0.0, 2.5) and setup.cutoff == 6.0 and setup.forces_to_exclude == ("Muscles",)
    (t0, t1), cutoff = setup.time_range, setup.cutoff
    live = OpenSimSolverID(files["osim"], files["xml"], files["mot"], setup.forces_to_exclude).run(t0, t1, cutoff)
    table, _ = run_opensim_id(files["mot"], files["xml"], files["osim"], t0=t0, t1=t1, cutoff=cutoff)
    assert live["time"].size == 151
    np.testing.assert_array_equal(table["time"].to_numpy(), live["time"])
    for col in [c for c in live if c != "time"]:
        d = table[col].to_numpy() - live[col]
        rms = float(np.sqrt(np.mean(d * d)))
        assert rms <= REFERENCE_RMS_TOLERANCE_NM, (col, rms)
    for coord in JOINT_COORDINATES:
        col = f"{coord}_moment"
        assert np.ptp(live[col]) > 20.0, col  # a real gait moment, not a vacuous match
        assert np.corrcoef(table[col], live[col])[0, 1] > 0.999, col


def test_live_solver_reproduces_stored_opensim_result(files):
    """The live OpenSim setup itself against OpenSim's stored ID result subject01_walk_ID.sto
    (opensim-models OutputReference, made by the InverseDynamicsTool from walk_Setup_ID.xml), so the
    comparison above is with a correctly configured OpenSim.  Tolerance: 0.01 N·m max for hip, knee
    and ankle — the tool solves at its resampled times (≤ 1.5 µs off the .mot's) and the .sto has 8
    significant digits.  Measured: ≤ 3e-3 N·m."""
    from gaitlab.io.opensim import read_storage

    live = OpenSimSolverID(files["osim"], files["xml"], files["mot"]).run(0.0, 2.5, 6.0)
    sto, _ = read_storage(files["sto"])
    for coord in JOINT_COORDINATES:
        col = f"{coord}_moment"
        ref = np.interp(live["time"], sto["time"], sto[col])
        assert np.max(np.abs(live[col] - ref)) <= 0.01, col
