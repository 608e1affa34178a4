"""Independent check solver: vectorised planar Newton–Euler of the sagittal chain (tests only).

Robotica 2023 (Rostami Barooji et al.) eq. 15–18, written per segment and solved bottom-up per
leg from the foot: for each segment with COM G, mass m, inertia I about G, proximal joint P,

    F_P = m a_G - m g - F_D
    M_P = I α - M_D - (r_P - r_G) × F_P - (r_D - r_G) × F_D

where (F_D, M_D) is the load at the distal end (ground load for the foot, minus the child's
proximal load otherwise) and × is the Y component ``r_z F_x - r_x F_z``.  The HAT closes the
chain: the base wrench is what remains.  Kinematics (COM accelerations, angular accelerations)
are derived here analytically from q, qd, qdd with their own rotation formulas — nothing is
shared with :mod:`gaitlab.model.sagittal` except the parameter dataclasses and the coordinate
names.  Output is in Pinocchio's generalised-force convention (``tau`` along each joint axis)
so it compares directly with :func:`gaitlab.dynamics.inverse_dynamics`.
"""

from __future__ import annotations

import numpy as np

G = 9.81
HIP, KNEE, ANKLE = -1.0, 1.0, -1.0  # joint axes as multiples of lab +Y (gaitlab conventions)


def _rot(theta: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Lab vector of segment-frame vector ``v`` ((2,) or (n, 2) as (x, z)) for rotation ``theta`` about +Y."""
    c, s = np.cos(theta), np.sin(theta)
    v = np.broadcast_to(v, (theta.shape[0], 2))
    return np.column_stack([c * v[:, 0] + s * v[:, 1], -s * v[:, 0] + c * v[:, 1]])


def _perp(u: np.ndarray) -> np.ndarray:
    """d/dθ of a rotated vector: (x, z) -> (z, -x)."""
    return np.column_stack([u[:, 1], -u[:, 0]])


def _cross(r: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Y component of r × f for (n, 2) (x, z) vectors."""
    return r[:, 1] * f[:, 0] - r[:, 0] * f[:, 1]


def _point(theta, omega, alpha, r, rd, rdd):
    """Lab position, velocity, acceleration of a point at segment-frame r(t) (relative to the frame origin)."""
    u = _rot(theta, r)
    ud = _rot(theta, rd)
    udd = _rot(theta, rdd)
    pos = u
    vel = omega[:, None] * _perp(u) + ud
    acc = alpha[:, None] * _perp(u) - (omega ** 2)[:, None] * u + 2 * omega[:, None] * _perp(ud) + udd
    return pos, vel, acc


def newton_euler(model, q, qd, qdd, loads=None):
    """Generalised forces of the sagittal chain by Newton–Euler.

    Parameters
    ----------
    model
        :class:`gaitlab.model.sagittal.SagittalModel` (only ``params``, ``legs``, ``sliding`` and
        ``coordinate_names`` are read).
    q, qd, qdd
        (n, nq) in ``model.coordinate_names`` order.
    loads
        ``{side: FootLoad}`` (force (n, 2) N, moment (n,) N·m about lab +Y through the origin).

    Returns
    -------
    (n, nq) generalised forces, Pinocchio convention.
    """
    names = list(model.coordinate_names)
    col = {k: i for i, k in enumerate(names)}
    n = q.shape[0]
    p = model.params
    tau = np.zeros((n, len(names)))
    zeros2 = np.zeros((n, 2))
    gvec = np.array([0.0, -G])

    pel = q[:, 0:2]
    pel_a = qdd[:, 0:2]
    th_h, om_h, al_h = q[:, 2], qd[:, 2], qdd[:, 2]
    hip_loads = []
    for side in model.legs:
        s = side[0]

        def c(name, arr, s=s):
            key = f"{s}_{name}"
            return arr[:, col[key]] if key in col else np.zeros(n)

        th_t = th_h + HIP * c("hip", q)
        om_t = om_h + HIP * c("hip", qd)
        al_t = al_h + HIP * c("hip", qdd)
        th_s = th_t + KNEE * c("knee", q)
        om_s = om_t + KNEE * c("knee", qd)
        al_s = al_t + KNEE * c("knee", qdd)
        th_f = th_s + ANKLE * c("ankle", q)
        om_f = om_s + ANKLE * c("ankle", qd)
        al_f = al_s + ANKLE * c("ankle", qdd)
        thigh, shank, foot = (p.segment(side, k) for k in ("thigh", "shank", "foot"))

        def joint_offset(joint, parent_len, arr_q, arr_qd, arr_qdd):
            r = np.column_stack([np.zeros(n), np.full(n, -parent_len)])
            rd, rdd = zeros2.copy(), zeros2.copy()
            if joint in model.sliding:
                r = r + np.column_stack([c(f"{joint}_tx", arr_q), c(f"{joint}_tz", arr_q)])
                rd = np.column_stack([c(f"{joint}_tx", arr_qd), c(f"{joint}_tz", arr_qd)])
                rdd = np.column_stack([c(f"{joint}_tx", arr_qdd), c(f"{joint}_tz", arr_qdd)])
            return r, rd, rdd

        # joint centres
        r, rd, rdd = joint_offset("knee", thigh.length, q, qd, qdd)
        dk, _, ak = _point(th_t, om_t, al_t, r, rd, rdd)
        knee, knee_a = pel + dk, pel_a + ak
        r, rd, rdd = joint_offset("ankle", shank.length, q, qd, qdd)
        da, _, aa = _point(th_s, om_s, al_s, r, rd, rdd)
        ankle, ankle_a = knee + da, knee_a + aa

        def com(origin, origin_a, th, om, al, seg):
            d, _, a = _point(th, om, al, seg.com, zeros2, zeros2)
            return origin + d, origin_a + a

        g_f, a_f = com(ankle, ankle_a, th_f, om_f, al_f, foot)
        g_s, a_s = com(knee, knee_a, th_s, om_s, al_s, shank)
        g_t, a_t = com(pel, pel_a, th_t, om_t, al_t, thigh)

        # foot: distal load = ground load (moment about the origin -> about G_f)
        if loads and side in loads:
            F_d = np.asarray(loads[side].force, dtype=float)
            M_d_about_G = np.asarray(loads[side].moment, dtype=float) - _cross(g_f, F_d)
        else:
            F_d, M_d_about_G = zeros2, np.zeros(n)
        F_a = foot.mass * a_f - foot.mass * gvec - F_d
        M_a = foot.inertia * al_f - M_d_about_G - _cross(ankle - g_f, F_a)
        # shank: distal load = -(ankle load) at the ankle
        F_k = shank.mass * a_s - shank.mass * gvec + F_a
        M_k = shank.inertia * al_s + M_a + _cross(ankle - g_s, F_a) - _cross(knee - g_s, F_k)
        # thigh
        F_h = thigh.mass * a_t - thigh.mass * gvec + F_k
        M_h = thigh.inertia * al_t + M_k + _cross(knee - g_t, F_k) - _cross(pel - g_t, F_h)

        tau[:, col[f"{s}_hip"]] = HIP * M_h
        tau[:, col[f"{s}_knee"]] = KNEE * M_k
        tau[:, col[f"{s}_ankle"]] = ANKLE * M_a
        for joint, th_parent, F in (("knee", th_t, F_k), ("ankle", th_s, F_a)):
            if joint in model.sliding:
                ex = _rot(th_parent, np.array([1.0, 0.0]))
                ez = _rot(th_parent, np.array([0.0, 1.0]))
                tau[:, col[f"{s}_{joint}_tx"]] = np.sum(ex * F, axis=1)
                tau[:, col[f"{s}_{joint}_tz"]] = np.sum(ez * F, axis=1)
        hip_loads.append((F_h, M_h))

    # HAT and base
    hat = p.hat
    d, _, a = _point(th_h, om_h, al_h, hat.com, zeros2, zeros2)
    g_h, a_h = pel + d, pel_a + a
    F_b = hat.mass * a_h - hat.mass * gvec + sum((F for F, _ in hip_loads), zeros2)
    M_b = hat.inertia * al_h + sum((M for _, M in hip_loads), np.zeros(n)) \
        - _cross(pel - g_h, hat.mass * a_h - hat.mass * gvec)
    tau[:, 0] = F_b[:, 0]
    tau[:, 1] = F_b[:, 1]
    tau[:, 2] = M_b
    return tau
