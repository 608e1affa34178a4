"""gaitlab.kinematics: the pelvis-frame position, chord geometry and functional (SCoRE) hip centre — known answers."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gaitlab.errors import InputError
from gaitlab.kinematics import (
    chord_geometry,
    chord_joint_centre,
    hjc_functional,
    hjc_harrington,
    pelvis_frame,
    point_in_pelvis,
)


def _pelvis(n: int = 50, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """ASIS / mid-PSIS markers (m) of a pelvis moving and turning, and its rotations (n, 3, 3)."""
    rng = np.random.default_rng(seed)
    rot = Rotation.from_rotvec(rng.normal(scale=0.3, size=(n, 3))).as_matrix()
    pos = rng.normal(scale=0.5, size=(n, 3))
    local = {"la": [0.0, 0.12, 0.0], "ra": [0.0, -0.12, 0.0], "mp": [-0.16, 0.0, 0.02]}
    pts = {k: pos + rot @ np.array(v) for k, v in local.items()}
    return pts["la"], pts["ra"], pts["mp"], rot


def test_point_in_pelvis_recovers_the_local_point():
    """A point fixed at (anterior 0.03, left -0.08, up -0.09) m from the mid-ASIS: recovered to 1e-12 m; the
    Harrington centres come out at the regression's offsets (PW 0.24 m: up -0.30 * 240 - 10.9 mm)."""
    la, ra, mp, _ = _pelvis()
    o, ex, ey, ez = pelvis_frame(la, ra, mp)
    p = o + 0.03 * ex - 0.08 * ey - 0.09 * ez
    assert np.allclose(point_in_pelvis(la, ra, mp, p), [0.03, -0.08, -0.09], atol=1e-12)
    h = point_in_pelvis(la, ra, mp, hjc_harrington(la, ra, mp)["left"])
    assert np.allclose(h[:, 2], (-0.30 * 240 - 10.9) * 1e-3, atol=1e-9)
    assert np.allclose(h[:, 1], (0.33 * 240 + 7.3) * 1e-3, atol=1e-9)


def test_chord_geometry_of_the_chord_function():
    """The chord function's centre is at the offset from the lateral marker with a right angle at it."""
    rng = np.random.default_rng(2)
    a = rng.normal(size=(20, 3)) * 0.01 + [0.0, 0.0, 0.5]
    c = rng.normal(size=(20, 3)) * 0.01 + [0.0, -0.05, 0.05]
    b = c + [0.05, 0.0, 0.15]
    j = chord_joint_centre(a, b, c, 0.043, 0.1)
    d, ang = chord_geometry(a, c, j)
    assert np.allclose(d, 0.043, atol=1e-12) and np.allclose(ang, np.pi / 2, atol=1e-9)


def test_functional_centre_recovers_a_ball_joint():
    """A thigh turning about a point fixed in the pelvis (pelvis-local (-0.05, 0.08, -0.08) m, thigh-local
    (0.01, 0.02, 0.25) m) by 3-D rotations: SCoRE recovers both to 1e-9 m (a frame with a NaN is left out); a
    single frame is refused."""
    la, ra, mp, _ = _pelvis(80)

    o, ex, ey, ez = pelvis_frame(la, ra, mp)
    rp = np.stack([ex, ey, ez], axis=2)
    rng = np.random.default_rng(5)
    rt = Rotation.from_rotvec(rng.normal(scale=0.4, size=(80, 3))).as_matrix()
    cp, ct = np.array([-0.05, 0.08, -0.08]), np.array([0.01, 0.02, 0.25])
    t_o = o + rp @ cp - rt @ ct
    t_o[7] = np.nan
    got_p, got_t, sv = hjc_functional(rp, o, rt, t_o)
    assert np.allclose(got_p, cp, atol=1e-9) and np.allclose(got_t, ct, atol=1e-9)
    assert sv.shape == (6,) and sv[-1] > 0
    with pytest.raises(InputError, match="expected at least 2"):
        hjc_functional(rp[:1], o[:1], rt[:1], t_o[:1])
