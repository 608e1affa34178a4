"""gaitlab.io.osim: the .osim reader and OpenSim's function types."""

from __future__ import annotations

import re

import numpy as np
import pytest

from gaitlab.errors import InputError
from gaitlab.io.osim import (
    Constant,
    LinearFunction,
    MultiplierFunction,
    NaturalCubicSpline,
    PiecewiseLinearFunction,
    PolynomialFunction,
    SimmSpline,
    euler_xyz,
    read_osim,
)

# ----------------------------------------------------------------------------- functions


def test_simmspline_interpolates_its_knots():
    x = np.array([-2.0944, -1.74533, -1.39626, -1.0472, -0.698132, -0.349066, -0.174533, 0.197344, 0.337395])
    y = np.array([-0.0032, 0.00179, 0.00411, 0.0041, 0.00212, -0.001, -0.0031, -0.005227, -0.005435])
    s = SimmSpline(x, y)
    np.testing.assert_allclose(s.value(x), y, atol=1e-15)


def test_simmspline_reproduces_a_cubic_exactly():
    """The Forsythe–Malcolm–Moler end conditions match the third derivative of the cubic through the
    four end knots, so cubic data are reproduced exactly (a natural spline would not)."""
    rng = np.random.default_rng(3)
    x = np.sort(rng.uniform(-2, 2, 9))
    p = np.array([0.7, -1.3, 0.4, 2.0])  # 0.7 x³ - 1.3 x² + 0.4 x + 2
    s = SimmSpline(x, np.polyval(p, x))
    xq = np.linspace(x[0], x[-1], 301)
    np.testing.assert_allclose(s.value(xq), np.polyval(p, xq), atol=1e-12)
    np.testing.assert_allclose(s.derivative(xq, 1), np.polyval(np.polyder(p), xq), atol=1e-10)
    np.testing.assert_allclose(s.derivative(xq, 2), np.polyval(np.polyder(p, 2), xq), atol=1e-9)
    natural = NaturalCubicSpline(x, np.polyval(p, x))
    assert np.max(np.abs(natural.value(xq) - np.polyval(p, xq))) > 1e-3


def test_simmspline_small_cases_and_extrapolation():
    line = SimmSpline([0.0, 2.0], [1.0, 5.0])
    np.testing.assert_allclose(line.value([-1.0, 1.0, 3.0]), [-1.0, 3.0, 7.0])
    three = SimmSpline([0.0, 1.0, 2.0], [0.0, 1.0, 4.0])  # x², reproduced by the parabolic end rule
    np.testing.assert_allclose(three.value([0.5, 1.5]), [0.25, 2.25], atol=1e-12)
    s = SimmSpline([0.0, 1.0, 2.0, 3.0, 4.0], [0.0, 1.0, 0.0, 1.0, 0.0])
    # outside the knots: straight line with the end slope, zero curvature
    b0, b1 = s.derivative(0.0), s.derivative(4.0)
    np.testing.assert_allclose(s.value(-0.5), -0.5 * b0)
    np.testing.assert_allclose(s.value(4.5), 0.5 * b1)
    assert s.derivative(-0.5, 2) == 0.0 and s.derivative(-0.5, 1) == b0
    with pytest.raises(ValueError):
        SimmSpline([0.0, 0.0, 1.0], [1.0, 2.0, 3.0])


def test_simple_functions():
    np.testing.assert_allclose(Constant(0.02).value([1.0, 2.0]), [0.02, 0.02])
    f = LinearFunction(2.0, -1.0)
    assert f.value(3.0) == 5.0 and f.derivative(3.0) == 2.0 and f.derivative(3.0, 2) == 0.0
    assert PolynomialFunction((1.0, 0.0, 0.0)).derivative(3.0) == 6.0
    pl = PiecewiseLinearFunction((0.0, 1.0, 3.0), (0.0, 2.0, 0.0))
    np.testing.assert_allclose(pl.value([0.5, 2.0, 4.0]), [1.0, 1.0, -1.0])
    m = MultiplierFunction(SimmSpline([0.0, 1.0, 2.0, 3.0], [0.0, 1.0, 8.0, 27.0]), 1.5)
    np.testing.assert_allclose(m.value(1.5), 1.5 * 1.5 ** 3, rtol=1e-12)
    np.testing.assert_allclose(m.derivative(1.5, 2), 1.5 * 6 * 1.5, rtol=1e-12)


def test_euler_xyz_is_body_fixed():
    a = np.array([0.3, -0.2, 0.5])
    rx = euler_xyz([a[0], 0, 0])
    ry = euler_xyz([0, a[1], 0])
    rz = euler_xyz([0, 0, a[2]])
    np.testing.assert_allclose(euler_xyz(a), rx @ ry @ rz)
    np.testing.assert_allclose(rz @ [1, 0, 0], [np.cos(0.5), np.sin(0.5), 0], atol=1e-15)


# ----------------------------------------------------------------------------- the real model


@pytest.fixture
def gait10(shared):
    path = shared("opensim", "gait10dof18musc/subject01.osim")
    return path, read_osim(path)


def test_body_masses(gait10):
    """Expected: every <mass> of the file's BodySet summed by a regex (independent of the XML parser);
    72.6 kg is the scaled subject01 model's mass."""
    path, m = gait10
    text = path.read_text(encoding="utf-8")
    bodyset = text[text.index("<BodySet"):text.index("</BodySet>")]
    masses = [float(v) for v in re.findall(r"<mass>([^<]+)</mass>", bodyset)]
    assert len(m.bodies) == len(masses) == 12
    assert m.total_mass == pytest.approx(sum(masses), abs=1e-9)
    assert m.total_mass == pytest.approx(72.6, abs=1e-6)
    assert m.bodies["pelvis"].mass == pytest.approx(11.3751712907406)
    np.testing.assert_allclose(m.bodies["torso"].mass_center, [-0.0323916, 0.34551, 0.0])
    np.testing.assert_allclose(np.diag(m.bodies["femur_r"].inertia), [0.170221, 0.044621, 0.179501])
    np.testing.assert_allclose(m.gravity, [0.0, -9.80665, 0.0])


def test_joints_and_coordinates(gait10):
    _, m = gait10
    assert [j.name for j in m.topological_joints()][:2] == ["ground_pelvis", "hip_r"]
    assert list(m.coordinates) == ["pelvis_tilt", "pelvis_tx", "pelvis_ty", "hip_flexion_r", "knee_angle_r",
                                   "ankle_angle_r", "hip_flexion_l", "knee_angle_l", "ankle_angle_l",
                                   "lumbar_extension"]
    knee = m.coordinates["knee_angle_r"]
    assert knee.range == pytest.approx((-2.0943951, 0.17453293))
    assert m.coordinates["pelvis_ty"].motion == "translational" and m.coordinates["pelvis_ty"].default == 1.015
    assert m.coordinates["hip_flexion_r"].motion == "rotational"
    hip = m.joint("hip_r")
    assert hip.type == "PinJoint" and hip.parent.body == "pelvis" and hip.child.body == "femur_r"
    np.testing.assert_allclose(hip.parent.translation, [-0.0724378, -0.0677247, 0.0855524])
    assert [(a.kind, a.coordinate) for a in hip.axes] == [("rotation", "hip_flexion_r")]
    assert m.joint("subtalar_r").axes == ()
    pelvis = m.joint("ground_pelvis")
    # translation3 is a constant 0.02 m (MultiplierFunction of a Constant, scale 1)
    t3 = [a for a in pelvis.axes if a.name == "translation3"][0]
    assert t3.coordinate is None and t3.function.is_constant and float(t3.function.value(0.0)) == pytest.approx(0.02)


def test_knee_spline_values_at_knots(gait10):
    """Expected values: the SimmSpline knots of knee_r translation1/2 in subject01.osim times the
    MultiplierFunction scale 1.14724 (both read from the file text)."""
    path, m = gait10
    knee = m.joint("knee_r")
    tx = [a for a in knee.axes if a.name == "translation1"][0]
    ty = [a for a in knee.axes if a.name == "translation2"][0]
    assert tx.coordinate == ty.coordinate == "knee_angle_r"
    assert isinstance(tx.function, MultiplierFunction) and tx.function.scale == pytest.approx(1.14724)
    xs = np.array([-2.0944, -1.74533, -1.39626, -1.0472, -0.698132, -0.349066, -0.174533, 0.197344, 0.337395,
                   0.490178, 1.52146, 2.0944])
    ys = np.array([-0.0032, 0.00179, 0.00411, 0.0041, 0.00212, -0.001, -0.0031, -0.005227, -0.005435, -0.005574,
                   -0.005435, -0.00525])
    np.testing.assert_allclose(tx.function.value(xs), 1.14724 * ys, atol=1e-15)
    np.testing.assert_allclose(ty.function.value(0.159149), 1.14724 * -0.395264, atol=1e-15)
    # between the knots the tibia moves a few mm over the gait range (the "a few mm")
    q = np.deg2rad(np.linspace(-70, 0, 71))
    span = np.ptp(np.column_stack([tx.function.value(q), ty.function.value(q)]), axis=0)
    assert np.all((span > 0.002) & (span < 0.02))  # measured: 10.2 mm (tx), 14.2 mm (ty)


def test_other_osim_parses(shared):
    """gait2354 (3-D joints with offset orientations) parses; same subject mass."""
    m = read_osim(shared("opensim", "gait2354/subject01_simbody.osim"))
    assert m.total_mass == pytest.approx(72.6, abs=1e-6)
    assert len(m.coordinates) == 23


# ----------------------------------------------------------------------------- bad input

_MIN = """<?xml version="1.0" encoding="UTF-8" ?>
<OpenSimDocument Version="40000"><Model name="m">
<BodySet name="bodyset"><objects>{bodies}</objects></BodySet>
<JointSet name="jointset"><objects>{joints}</objects></JointSet>
</Model></OpenSimDocument>"""
_BODY = '<Body name="b"><mass>{mass}</mass><mass_center>0 -0.5 0</mass_center><inertia>1 1 1 0 0 0</inertia></Body>'
_PIN = """<PinJoint name="j"><socket_parent_frame>/ground</socket_parent_frame>
<socket_child_frame>/bodyset/b</socket_child_frame><coordinates><Coordinate name="q">
<default_value>0</default_value><range>-1 1</range></Coordinate></coordinates></PinJoint>"""


def _write(tmp_path, text, name="m.osim"):
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def test_minimal_model_parses(tmp_path):
    m = read_osim(_write(tmp_path, _MIN.format(bodies=_BODY.format(mass="2.0"), joints=_PIN)))
    assert m.total_mass == 2.0 and list(m.coordinates) == ["q"]
    assert m.joints[0].parent.body == "ground" and m.joints[0].child.body == "b"


@pytest.mark.parametrize("text, field", [
    ("not xml at all", None),
    ('<?xml version="1.0"?><Other/>', None),
    ('<?xml version="1.0"?><OpenSimDocument Version="30000"><Model/></OpenSimDocument>', "Version"),
    (_MIN.format(bodies=_BODY.format(mass="abc"), joints=_PIN), "Body[b]/mass"),
    (_MIN.format(bodies=_BODY.format(mass="-1"), joints=_PIN), "Body[b]/mass"),
    (_MIN.format(bodies=_BODY.format(mass="1"), joints=_PIN.replace("PinJoint", "BallJoint")), "BallJoint[j]"),
    (_MIN.format(bodies=_BODY.format(mass="1"), joints=_PIN.replace("/ground", "/bodyset/nowhere")),
     "PinJoint[j]/parent"),
    (_MIN.format(bodies="", joints=""), "BodySet"),
])
def test_bad_models_raise_input_error(tmp_path, text, field):
    p = _write(tmp_path, text)
    with pytest.raises(InputError) as exc:
        read_osim(p)
    assert exc.value.path == p
    if field is not None:
        assert exc.value.field == field
    assert "\n" not in str(exc.value)


def test_entity_expansion_refused(tmp_path):
    bomb = ('<?xml version="1.0"?><!DOCTYPE x [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;">]>'
            '<OpenSimDocument Version="40000"><Model name="&b;"/></OpenSimDocument>')
    with pytest.raises(InputError, match="forbidden XML"):
        read_osim(_write(tmp_path, bomb))


def test_missing_and_empty_files(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        read_osim(tmp_path / "absent.osim")
    with pytest.raises(InputError, match="file size 0"):
        read_osim(_write(tmp_path, ""))


def test_id_setup(tmp_path):
    from gaitlab.io.osim import read_id_setup

    p = _write(tmp_path, """<?xml version="1.0"?><OpenSimDocument Version="30000"><InverseDynamicsTool name="x">
<model_file>m.osim</model_file><time_range> 0.5 1.5</time_range>
<lowpass_cutoff_frequency_for_coordinates>-1</lowpass_cutoff_frequency_for_coordinates>
</InverseDynamicsTool></OpenSimDocument>""", "setup.xml")
    s = read_id_setup(p)
    assert s.time_range == (0.5, 1.5) and s.cutoff is None and s.model_file == "m.osim"
    bad = _write(tmp_path, '<?xml version="1.0"?><InverseDynamicsTool><time_range>2 1</time_range>'
                           '</InverseDynamicsTool>', "bad.xml")
    with pytest.raises(InputError) as exc:
        read_id_setup(bad)
    assert exc.value.field == "time_range"
    with pytest.raises(InputError):
        read_id_setup(_write(tmp_path, "<Other/>", "other.xml"))
