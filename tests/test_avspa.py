"""AVSPA model tests: eq. 3 analytic cases, inverse, identification, actuators, gait simulation."""

import numpy as np
import pytest

from gaitlab.errors import InputError
from gaitlab.prosthesis import avspa


def test_eq3_cantilever_analytic():
    """K = 3nEI(x+a)^2/x^3 equals n x (torque/rotation of a cantilever loaded at radius x+a), exact."""
    x, a, inertia = 0.02, 0.01, avspa.I_CP_M4
    p = 1.0  # N at the roller
    delta = p * x**3 / (3 * avspa.E_NITINOL_PA * inertia)  # eq. 2
    k_one = (p * (x + a)) / (delta / (x + a))
    assert avspa.leaf_stiffness(x, a, inertia) == pytest.approx(avspa.N_SPRING_PAIRS * k_one, rel=1e-12)


def test_inverse_roundtrip_and_monotonic():
    """x(K) by brentq inverts eq. 3 to 1e-9 m; stiffness falls monotonically with roller travel."""
    g = avspa.Geometry(0.02, 0.0018)
    r = np.linspace(0, avspa.ROLLER_TRAVEL_M, 50)
    k = g.stiffness(r, "cd")
    assert np.all(np.diff(k) < 0)
    for ri in (0.0, 0.014, 0.0271, 0.035):
        assert g.roller_for(float(g.stiffness(ri, "cd")), "cd") == pytest.approx(ri, abs=1e-8)
    # saturation outside the range, not an error
    assert g.roller_for(1e9, "cp") == 0.0 and g.roller_for(1e-6, "cp") == avspa.ROLLER_TRAVEL_M
    # dK/dr matches a finite difference
    h = 1e-7
    fd = (g.stiffness(0.02 + h, "cp") - g.stiffness(0.02 - h, "cp")) / (2 * h)
    assert g.dstiffness(0.02, "cp") == pytest.approx(fd, rel=1e-5)


def test_binary_switching_sign():
    """Eq. 4 in gaitlab signs: dorsiflexing deflection -> CD spring (I ratio 2 -> twice the torque)."""
    g = avspa.Geometry(0.02, 0.0018)
    t_cd = avspa.torque(0.1, 0.0, 0.02, g)
    t_cp = avspa.torque(-0.1, 0.0, 0.02, g)
    assert t_cd > 0 > t_cp
    assert t_cd / -t_cp == pytest.approx(avspa.I_CD_M4 / avspa.I_CP_M4, rel=1e-12)


def test_identification_reproduces_measured_ranges():
    """Fit to AVSPA §IV.A ranges: every target within 16 % (measured ranges are mutually inconsistent
    by up to ~15 %: 0.06 vs 1.67/29.74 N·m/deg), soft-end errors within 2x the published 14-35 mm
    RMSE (7.7 % / 8.4 %, Fig. 8b). Geometry physically plausible: a 10-40 mm, offset 0.5-5 mm."""
    idf = avspa.identify_geometry()
    assert np.all(np.abs(idf.residual_pct) < 16)
    assert abs(idf.residual_pct[1]) < 2 * 7.7 and abs(idf.residual_pct[3]) < 2 * 8.4
    assert 0.01 < idf.geometry.a < 0.04 and 0.0005 < idf.geometry.offset < 0.005


def test_paper_model_fit_reproduces_published_error_at_zero():
    """Fitting the model values implied by the published x=0 errors (118.1 / 241.1 N·m/deg =
    141.7 / 148.9 %, AVSPA §IV.A) is exactly achievable: the CD/CP model ratio at 0 mm is the I ratio 2
    and the implied values are 201.4 / 403.0 N·m/deg (ratio 2.001). Tolerance 0.5 %."""
    idf = avspa.identify_geometry(avspa.paper_model_targets())
    assert abs(idf.residual_pct[0]) < 0.5 and abs(idf.residual_pct[1]) < 0.5
    k0 = idf.geometry.stiffness(0.0, "cp") * avspa.DEG
    assert k0 == pytest.approx(118.1 / 1.417 + 118.1, rel=5e-3)


def test_actuator_speeds():
    """Full travel takes 0.8 s softening and 0.9/1.0/1.3 s stiffening at 1/1.67/2 N·m (AVSPA §IV.C), 1 ms steps."""
    dt = 1e-3

    def travel(r0, r1, load):
        r, t = r0, 0.0
        while abs(r - r1) > 1e-12:
            r = avspa.roller_step(r, r1, load, dt)
            t += dt
        return t

    assert travel(0.0, avspa.ROLLER_TRAVEL_M, 1.0) == pytest.approx(0.8, abs=2e-3)
    for load, ts in avspa.STIFFEN_FULL_TRAVEL_S.items():
        assert travel(avspa.ROLLER_TRAVEL_M, 0.0, load) == pytest.approx(ts, abs=2e-3)
    y = avspa.rate_limit(np.r_[0.0, np.ones(10)], 0.01, avspa.PRINCIPAL_MAX_SPEED_RAD_S)
    assert np.max(np.diff(y)) <= avspa.PRINCIPAL_MAX_SPEED_RAD_S * 0.01 + 1e-15


def _synthetic_cycle():
    t = np.linspace(0, 1.0, 101)
    angle = np.radians(10) * np.sin(2 * np.pi * t) * (t < 0.6)
    moment = np.where(t < 0.6, 60 * np.sin(np.pi * t / 0.6), 0.0)
    ev = {"HS": 0.0, "FF": 0.1, "HO": 0.4, "TO": 0.6, "HS_next": 1.0}
    return t, angle, moment, ev


def test_simulation_modes_and_energy():
    """Passive: roller never moves, zero secondary-motor energy (self-locking screw); semi-active moves
    the roller and stiffens in swing (stiffness at swing peak > at TO); torque zero in swing."""
    g = avspa.identify_geometry().geometry
    t, a, m, ev = _synthetic_cycle()
    p = avspa.simulate(t, a, m, ev, "passive", g, mass=60.0)
    s = avspa.simulate(t, a, m, ev, "semi-active", g, mass=60.0)
    assert p.metrics["motor_energy_J"] == 0.0 and np.ptp(p.roller) == 0.0
    assert s.metrics["motor_on_s"] > 0
    assert np.all(s.torque[~s.stance] == 0)
    i_to = np.flatnonzero(~s.stance)[0]
    assert s.metrics["swing_peak_stiffness_Nm_rad"] >= float(g.stiffness(s.roller[i_to], "cd"))
    assert s.roller[-1] >= s.roller[~s.stance].min()  # softened again for the next heel strike
    with pytest.raises(InputError):
        avspa.simulate(t, a, m, ev, "turbo", g)
    with pytest.raises(InputError):
        avspa.simulate(t, a, m, {"HS": 0.0}, "passive", g)


def test_leg2d_reference_simulation(shared):
    """Real gait (leg2d, 67.2 kg): torque applied per kg (peak 1.79 N·m, inside the 1-2 N·m bench loads);
    semi-active stiffness RMSE and swing delay are finite; the active push-off delay is reported next to
    the published 0.21 s (AVSPA §IV.E) within 0.15 s (different gait and command)."""
    shared("gaitanalysistoolkit", "leg2d_refresults_DERIVED.csv")
    from gaitlab.prosthesis.gait_input import load_gait

    rec = load_gait()
    c = rec.cycle(0)
    g = avspa.identify_geometry().geometry
    sims = {mo: avspa.simulate(c.time, c.angle, c.moment, c.strides[0].as_dict(), mo, g, mass=rec.mass)
            for mo in avspa.MODES}
    assert np.max(np.abs(sims["passive"].torque_desired)) == pytest.approx(120.507 / 67.2, rel=1e-2)
    assert np.isfinite(sims["semi-active"].metrics["stiffness_rmse_Nm_rad"])
    assert abs(sims["active"].metrics["swing_delay_s"] - avspa.SWING_STIFFENING_DELAY_S) < 0.15


def test_leg2d_per_kg_scenario_reports_saturation(shared):
    """leg2d per-kg gait: the desired stiffness T/dtheta is mostly below the softest stance setting, so the
    RMSE vs the desired stiffness is positive in every mode (the active mode's RMSE vs the clipped command is 0
    because the roller sits at its 35 mm end stop). Measured: 95 % / 95 % / 100 % of stance saturated."""
    shared("gaitanalysistoolkit", "leg2d_refresults_DERIVED.csv")
    from gaitlab.prosthesis.gait_input import load_gait

    rec = load_gait()
    c = rec.cycle(0)
    g = avspa.identify_geometry().geometry
    for mo in avspa.MODES:
        s = avspa.simulate(c.time, c.angle, c.moment, c.strides[0].as_dict(), mo, g, mass=rec.mass)
        assert s.metrics["below_range_fraction"] > 0.9
        assert s.metrics["stiffness_rmse_Nm_rad"] > s.metrics["stiffness_rmse_clipped_Nm_rad"]
        assert s.metrics["stiffness_rmse_Nm_rad"] > 1.0
        k = np.isfinite(s.stiffness_desired)
        lo = float(g.stiffness(avspa.STANCE_ROLLER_RANGE_M[1], "cd"))
        assert np.all(s.stiffness_command[k] >= min(lo, float(g.stiffness(0.035, "cp"))) - 1e-9)


# ----------------------------------------------------------------------------- HMI (echo control)

def test_hmi_mean_from_published_rmse():
    """0.75 N·m/rad is 6.9 % of the desired stiffness (AVSPA §IV.E) -> mean desired 10.87 N·m/rad (exact)."""
    assert avspa.hmi_mean_desired_stiffness() == pytest.approx(0.75 / 0.069, rel=1e-12)


def test_hmi_stiffness_map_mean_and_range():
    """The map's mean over the design angles is the published 10.87 N·m/rad (1e-12), the command stays inside
    the CP stance range (eq. 3 at 35 and 14 mm) and touches one end of it (largest admissible gain)."""
    g = avspa.identify_geometry().geometry
    a = np.radians(np.r_[np.linspace(-15, 10, 40), 3.0, 4.0])
    m = avspa.hmi_stiffness_map(a, g)
    k = m["gain"] * a + m["offset"]
    assert k.mean() == pytest.approx(avspa.hmi_mean_desired_stiffness(), rel=1e-12)
    assert m["k_min"] == pytest.approx(float(g.stiffness(0.035, "cp"))) and m["k_max"] == pytest.approx(
        float(g.stiffness(0.014, "cp")))
    assert k.min() >= m["k_min"] - 1e-9 and k.max() <= m["k_max"] + 1e-9
    assert min(k.min() - m["k_min"], m["k_max"] - k.max()) == pytest.approx(0.0, abs=1e-9)
    assert m["gain"] > 0
    with pytest.raises(InputError):
        avspa.hmi_stiffness_map(np.zeros(10), g)


class _ConstantEstimator:
    """Test double with the EchoController interface: always estimates ``value`` rad."""

    window = 3

    def __init__(self, value: float, gain: float, offset: float):
        self.value, self.gain, self.offset = value, gain, offset

    def step(self, sample: float) -> float:
        return self.value


def test_hmi_constant_command_exact_tracking_and_swing_delay():
    """Constant stance command K: the roller starts at x(K), so the stance RMSE is 0 (1e-9 N·m/rad). After TO it
    steps to the 14 mm swing setting at the unloaded lead-screw speed (35 mm / 0.9 s, §IV.C): delay =
    (x(K) - 14 mm) / (35 mm / 0.9 s) within one 1 ms step, peak = K_cp(14 mm); back to x(K) by the next HS."""
    g = avspa.identify_geometry().geometry
    k_target = 10.0
    t = np.arange(0, 4.0, 1 / 80)
    ctl = _ConstantEstimator(0.0, 5.0, k_target)
    lo, hi = float(g.stiffness(0.035, "cp")), float(g.stiffness(0.014, "cp"))
    strides = [(0.5, 1.3, 2.3), (2.3, 3.1, 3.9)]
    sim = avspa.simulate_hmi(t, np.zeros_like(t), ctl, strides, g, lo, hi)
    assert sim.metrics["stiffness_rmse_Nm_rad"] == pytest.approx(0.0, abs=1e-9)
    assert sim.metrics["desired_mean_Nm_rad"] == pytest.approx(k_target, rel=1e-12)
    r = g.roller_for(k_target, "cp")
    expected = (r - avspa.SWING_ROLLER_M) / (avspa.ROLLER_TRAVEL_M / avspa.STIFFEN_FULL_TRAVEL_S[1.0])
    for p in sim.per_stride:
        assert p["delay_s"] == pytest.approx(expected, abs=1.5e-3)
        assert p["peak_Nm_rad"] == pytest.approx(hi, rel=1e-9)
    i_hs = np.searchsorted(sim.time, 2.3)
    assert sim.stiffness[i_hs] == pytest.approx(k_target, rel=1e-6)
    # equilibrium angle follows the (constant) estimate exactly
    assert sim.metrics["eq_rmse_deg"] == pytest.approx(0.0, abs=1e-12)
    with pytest.raises(InputError):
        avspa.simulate_hmi(t, np.zeros_like(t), ctl, [(5.0, 5.5, 6.0)], g, lo, hi)


def test_hmi_scenario_on_xsens_opensense(shared, tmp_path):
    """AVSPA §IV.E reproduced with gaitlab.echo on xsens_opensense (bilateral shank + foot Xsens, 80 Hz; echo MLP
    trained on the first 70 %, seed 0): stance stiffness RMSE measured 0.82 N·m/rad (7.9 %) vs published 0.75
    (6.9 %), tolerance: within a factor 2 of the published values (different subject and estimator, gain/offset
    identified); swing stiffening delay measured 0.126 s vs 0.21 s, tolerance 50 %. The estimate comes from the
    streaming EchoController (it differs from the measured right angle)."""
    shared("xsens_opensense", "MT_012005D6_009-001_00B4227D.txt")
    from gaitlab.stages.prosthesis import run

    res = run(None, tmp_path, model="avspa", mode="semi-active")
    h = res["avspa"]["hmi_echo"]
    rmse, pct = avspa.STANCE_STIFFNESS_RMSE_NM_RAD, avspa.STANCE_STIFFNESS_RMSE_PCT
    assert 0.5 * rmse < h["stiffness_rmse_Nm_rad"] < 2 * rmse
    assert 0.5 * pct < h["stiffness_rmse_pct"] < 2 * pct
    assert abs(h["swing_delay_s"] - avspa.SWING_STIFFENING_DELAY_S) < 0.5 * avspa.SWING_STIFFENING_DELAY_S
    assert h["stiffness_map"]["k_mean"] == pytest.approx(avspa.hmi_mean_desired_stiffness())
    assert h["saturated_fraction"] < 0.05 and h["n_strides"] >= 2
    assert 1.0 < h["echo_estimate_rmse_deg"] < 15.0
    assert (tmp_path / "avspa_hmi.png").is_file() and (tmp_path / "avspa_hmi.csv").is_file()
    names = {c["name"] for c in res["checks"]}
    assert {"AVSPA HMI stance stiffness RMSE", "AVSPA HMI swing stiffening delay"} <= names
    # issue keys kept
    assert {"a_m", "offset_m", "rmse_pct"} <= set(res["avspa"]["identified"])
    assert {"stiffness_rmse_Nm_rad", "swing_delay_s", "motor_energy_J"} <= set(res["avspa"]["modes"]["semi-active"])
