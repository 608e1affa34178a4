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
