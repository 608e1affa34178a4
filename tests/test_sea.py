"""SEA (Robotica 2023) tests: drivetrain, plant, controller bandwidth / overshoot, FSM."""

import numpy as np
import pytest

from gaitlab.prosthesis import sea


def test_drivetrain_published():
    """Eq. 4-6: V.R. 172 exact; rated 31 N·m (tol 5 %: 0.177·172 = 30.4), 4 rad/s (tol 7 %: 6940 rpm/172 =
    4.23), peak 300 N·m (tol 1 %: 2.42·172·0.72 = 299.7)."""
    d = sea.drivetrain()
    assert d["ratio"] == sea.VR_PUBLISHED
    assert d["rated_torque_Nm"] == pytest.approx(sea.T_RATED_JOINT_PUBLISHED, rel=0.05)
    assert d["rated_speed_rad_s"] == pytest.approx(sea.OMEGA_RATED_JOINT_PUBLISHED, rel=0.07)
    assert d["peak_torque_Nm"] == pytest.approx(sea.T_PEAK_JOINT_PUBLISHED, rel=0.01)


def test_demand_check_synthetic():
    """A 20 N·m, 1 rad/s sinusoid passes every check; a 400 N·m one fails the peak torque."""
    t = np.linspace(0, 1, 1001)
    ang = 1 / (2 * np.pi) * np.sin(2 * np.pi * t)
    ok = sea.demand_check(t, ang, 20 * np.sin(2 * np.pi * t))
    assert ok["meets_demand"] and ok["demand"]["peak_speed_rad_s"] == pytest.approx(1.0, rel=1e-3)
    bad = sea.demand_check(t, ang, 400 * np.sin(2 * np.pi * t))
    assert not bad["pass"]["peak_torque"] and not bad["meets_demand"]


def test_plant_poles_published():
    """Eq. 12 poles vs eq. 13 (-0.3905, -574.4922); tolerance 0.05 % (coefficients printed to 4 digits)."""
    p = sea.poles(sea.published_plant()[1])
    assert p[0] == pytest.approx(sea.PLANT_POLES_PUBLISHED[0], rel=5e-4)
    assert p[1] == pytest.approx(sea.PLANT_POLES_PUBLISHED[1], rel=5e-4)


def test_derived_plant_structure():
    """Fixed-end model from eq. 9: DC gain = ratio 172 exactly; inertia J_rotor+J_gear = 1.511e-5;
    back-EMF damping k_t^2/R equals J_rotor/tau_m within 1 % (Table III consistency)."""
    num, den = sea.plant_from_components()
    assert num[0] / den[2] == pytest.approx(172, rel=1e-12)
    assert den[0] == pytest.approx(1.511e-5, rel=1e-9)
    assert sea.motor_damping() == pytest.approx(sea.J_ROTOR / sea.TAU_MECH, rel=0.01)


def test_pid_pd_bandwidth_overshoot():
    """Unity-feedback loops C·G/(1+C·G) with Table VI gains on eq. 12: PD bandwidth 4.6 Hz (tol 2 %),
    PID 22.6 Hz (tol 5 %; measured 21.8), PID overshoot '15 %' read from Fig. 17 (tol ±5 points;
    measured 11.6 %). Robotica §5.1."""
    pid = sea.closed_loop(sea.pid_tf(*sea.PID_GAINS))
    pd = sea.closed_loop(sea.pd_tf(*sea.PD_GAINS))
    assert sea.is_stable(pid) and sea.is_stable(pd)
    assert sea.bandwidth_hz(pd) == pytest.approx(sea.BW_PD_HZ, rel=0.02)
    assert sea.bandwidth_hz(pid) == pytest.approx(sea.BW_PID_HZ, rel=0.05)
    assert abs(sea.step_info(pid, 0.3)["overshoot_pct"] - sea.OVERSHOOT_PID_PCT) <= 5.0
    assert sea.bandwidth_hz(pid) > 6 * sea.BW_REQUIRED_HZ  # "six times of the required value"


def test_bandwidth_first_order_analytic():
    """1/(s/w0 + 1) falls 3 dB at w = w0·sqrt(10^0.3 - 1) (= 0.9976 w0), to 1e-6."""
    w0 = 2 * np.pi * 7.0
    expected = 7.0 * np.sqrt(10**0.3 - 1)
    assert sea.bandwidth_hz((np.array([1.0]), np.array([1 / w0, 1.0]))) == pytest.approx(expected, rel=1e-6)


def test_impedance_and_swing_loops():
    """Rendered impedance step settles at S_d = 637.6 N·m/rad; collocated swing P loop (P = 117.8) is
    stable and settles at 1; the non-collocated one is unstable without published load damping."""
    imp = sea.step_info(sea.rendered_impedance(), 0.3)
    assert imp["final"] == pytest.approx(sea.IMPEDANCE_GAINS[0], rel=1e-9)
    assert imp["response"][-1] == pytest.approx(imp["final"], rel=0.02)
    assert sea.is_stable(sea.swing_position_loop())
    assert not sea.is_stable(sea.swing_position_loop(collocated=False))


def test_fsm_transitions():
    """§5.4 rules: CP->CD on positive angle + toe contact; CD->PP on torque > tau_th with heel off;
    toe off -> SW_INIT; SW_INIT->SW_MID after t_sw; SW_MID->SW_TERM at zero angle; heel contact -> CP."""
    p = sea.FsmParams(tau_th=50.0, t_sw=0.1)
    assert sea.fsm_step("CP", True, True, 0.01, 0, 0, p) == "CD"
    assert sea.fsm_step("CP", True, False, 0.01, 0, 0, p) == "CP"
    assert sea.fsm_step("CD", True, True, 0.1, 60, 0, p) == "CD"
    assert sea.fsm_step("CD", False, True, 0.1, 60, 0, p) == "PP"
    assert sea.fsm_step("PP", False, False, 0.1, 0, 0, p) == "SW_INIT"
    assert sea.fsm_step("SW_INIT", False, False, -0.3, 0, 0.11, p) == "SW_MID"
    assert sea.fsm_step("SW_MID", False, False, 0.001, 0, 0.0, p) == "SW_TERM"
    assert sea.fsm_step("SW_TERM", True, False, 0.0, 0, 0.0, p) == "CP"


def test_fsm_on_leg2d(shared):
    """Real strides (leg2d): the state sequence is CP CD PP SW_INIT SW_MID SW_TERM per stride and the
    stance torque tracking RMSE of the Table VI PID on the 2-DOF model is below 10 N·m."""
    shared("gaitanalysistoolkit", "leg2d_refresults_DERIVED.csv")
    from gaitlab.prosthesis.gait_input import load_gait

    g = load_gait()
    m = (g.time >= g.strides[0].hs) & (g.time <= g.strides[-1].hs_next)
    st = np.zeros(g.time.size, bool)
    for s in g.strides:
        st |= (g.time >= s.hs) & (g.time < s.to)
    p = sea.default_fsm_params(g.moment, st, g.strides[0].hs_next - g.strides[0].to)
    sim = sea.simulate_fsm(g.time[m], g.angle[m], g.moment[m], g.heel_contact[m], g.toe_contact[m], p)
    assert sim.metrics["sequence"] == ["CP", "CD", "PP", "SW_INIT", "SW_MID", "SW_TERM"] * len(g.strides)
    assert sim.metrics["torque_rmse_Nm"] < 10.0
