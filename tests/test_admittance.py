"""Admittance controller tests (Karakasis et al. §II.C, §III.A, Table I)."""

import numpy as np
import pytest

from gaitlab.errors import InputError
from gaitlab.prosthesis import admittance as ad


def test_quasi_stiffness_of_linear_loop():
    """A moment-angle curve M = K q (smooth angle) has mid-stance quasi-stiffness K in every cycle (tol 1e-6):
    the tangent of a straight line is its slope whatever the filter does to both signals."""
    t = np.arange(0, 1.2, 0.01)
    q = 0.2 * np.sin(2 * np.pi * t / 1.2)
    k = 300.0
    ks = ad.midstance_quasi_stiffness([q, q], [k * q + 5.0, k * q + 5.0], 100.0)
    assert ks.shape == (2,)
    assert ks == pytest.approx(k, rel=1e-6)
    with pytest.raises(InputError):
        ad.midstance_quasi_stiffness([np.zeros(5)], [np.zeros(5)], 100.0)
    with pytest.raises(InputError, match="undefined"):  # angle stationary at mid-stance
        ad.midstance_quasi_stiffness([np.zeros(120)], [np.zeros(120)], 100.0)


def test_quasi_stiffness_is_gaitlab_stiffness_midstance():
    """The admittance quasi-stiffness is gaitlab.stiffness.midstance_stiffness on the joined cycles (exact):
    mid-stance at HS + 0.65 * 0.60 of each cycle, 2nd-order 5 Hz Butterworth (stability paper §III.A)."""
    from gaitlab.stiffness import midstance_stiffness

    rng = np.random.default_rng(1)
    cyc = []
    for n in (110, 118, 105):
        t = np.arange(n) / 100.0
        q = 0.15 * np.sin(2 * np.pi * t / (n / 100.0)) + 0.01 * rng.standard_normal(n)
        cyc.append((q, 250 * q + 30 * q**2 + rng.standard_normal(n)))
    ks = ad.midstance_quasi_stiffness([c[0] for c in cyc], [c[1] for c in cyc], 100.0)
    time, table = ad.cycle_table([c[0].size for c in cyc], 100.0)
    assert table["HS"].tolist() == [0.0, 1.10, 2.28] and table["HS_next"].iloc[-1] == pytest.approx(3.33)
    per, _ = midstance_stiffness(time, np.concatenate([c[0] for c in cyc]), np.concatenate([c[1] for c in cyc]),
                                 table)
    assert np.array_equal(ks, per["k"].to_numpy())
    assert per["t_midstance"].to_numpy() == pytest.approx(table["HS"] + 0.39 * (table["HS_next"] - table["HS"]))


def test_rigid_ground_exact_tracking_static():
    """Without ground compliance the moment is the reference and eq. 2 holds exactly with the
    one-sample (100 Hz) loop delay: q[k] = q_e[k] + M[k-1]/K_d (to 1e-12)."""
    n = 121
    t = np.arange(n) / 100.0
    q_ref = 0.1 * np.sin(2 * np.pi * t / 1.2)
    m_ref = 200.0 * q_ref + 0.0
    run = ad.simulate([(q_ref, m_ref)], kd=10 / ad.DEG, mass=70.0, k_ground=0.0)
    kd = 10 / ad.DEG
    assert np.allclose(run.moment, m_ref, atol=1e-12)
    assert np.allclose(run.angle[1:], run.angle_eq[1:] + run.moment[:-1] / kd, atol=1e-12)


def test_leg2d_tracks_kd(shared):
    """Real gait (leg2d, 2 cycles) on the 30 kN/m surface: mid-stance quasi-stiffness within 10 % of
    K_d = 10/15/20 N·m/deg (§III.A) and within 10 % of the published 10.1/15.3/21.4 (Table I)."""
    shared("gaitanalysistoolkit", "leg2d_refresults_DERIVED.csv")
    from gaitlab.prosthesis.gait_input import load_gait
    from gaitlab.signal import resample

    g = load_gait()
    cycles = []
    for k in range(len(g.strides)):
        c = g.cycle(k)
        tn = c.time[0] + np.arange(int(round(c.strides[0].duration * 100))) / 100
        cycles.append((resample(c.time, c.angle, tn), resample(c.time, c.moment, tn)))
    for kd, (pub, _) in zip(ad.KD_NM_DEG, ad.QUASI_STIFFNESS_PUBLISHED, strict=True):
        qs = np.mean(ad.simulate(cycles, kd / ad.DEG, g.mass).quasi_stiffness) * ad.DEG
        assert qs == pytest.approx(kd, rel=0.10)
        assert qs == pytest.approx(pub, rel=0.10)


def test_bad_inputs():
    with pytest.raises(InputError):
        ad.simulate([(np.zeros(50), np.zeros(50))], kd=-1.0, mass=70.0)
    with pytest.raises(InputError):
        ad.simulate([(np.zeros(50), np.zeros(50))], kd=1.0, mass=float("nan"))


def test_loop_gain_and_instability_on_stiff_ground():
    """Loop gain = k_g d² / K_d with d = |M_ref(mid-stance)| / (m g) (exact); above 1 the one-sample-delay loop
    diverges (the deviation from the reference alternates and grows), below 1 it stays bounded."""
    n = 120
    t = np.arange(n) / 100.0
    q_ref = 0.1 * np.sin(2 * np.pi * t / 1.2)
    m_ref = 60.0 + 400.0 * q_ref
    i_ms = int(round(0.6 * 0.65 * (n - 1)))
    d = abs(m_ref[i_ms]) / (70.0 * ad.G)
    k_gr = ad.GROUND_STIFFNESS_N_M * d * d
    stable = ad.simulate([(q_ref, m_ref)], kd=2.0 * k_gr, mass=70.0)
    assert stable.loop_gain[0] == pytest.approx(0.5, rel=1e-12) and stable.stable
    unstable = ad.simulate([(q_ref, m_ref)], kd=0.5 * k_gr, mass=70.0)
    assert unstable.loop_gain[0] == pytest.approx(2.0, rel=1e-12) and not unstable.stable
    dev_s, dev_u = np.abs(stable.angle - q_ref), np.abs(unstable.angle - q_ref)
    assert dev_u[-10:].max() > 1e3 * dev_u[1:10].max() and dev_s.max() < 1.0
