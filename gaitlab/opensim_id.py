"""Inverse dynamics of an OpenSim model with Pinocchio: the OpenSim route of issue 3 §6b.

The ``.osim`` joint definitions are honoured as written: every non-constant axis of a
joint transform becomes one Pinocchio joint (prismatic or revolute about that axis),
constant axes become fixed offsets, weld joints merge their child body into the parent.
Each Pinocchio joint variable is a function of one OpenSim coordinate,
``q_pin = f(q)`` (identity for ordinary axes; the ``SimmSpline`` tibia translations of the
gait10dof18musc knee), so

* velocities and accelerations follow by the chain rule,
  ``v_pin = f'(q) q̇`` and ``a_pin = f'(q) q̈ + f''(q) q̇²``;
* the generalized force of a coordinate collects its Pinocchio joints,
  ``τ_q = Σ_k f_k'(q) τ_k`` — for the knee ``τ_knee = τ_θ + τ_tx · dtx/dθ + τ_ty · dty/dθ``.

External loads (ground reaction force, centre of pressure and free torque, expressed in
ground, applied to a named body as OpenSim's ``ExternalForce``) enter ``pinocchio.rnea``
as spatial forces in the local frame of the body's joint.

Frames: the Pinocchio model is built in gaitlab's lab frame (X forward, Y left, Z up):
OpenSim vectors ``(x, y, z)`` (X forward, Y up, Z right) map to ``(x, -z, y)``
(:data:`R_GAITLAB_FROM_OPENSIM`), inertias to ``R I Rᵀ``.  Generalized coordinates and
forces keep OpenSim's names, units and signs (rad, m, N·m, N); :func:`gaitlab_joint_table`
converts them to gaitlab's conventions (hip flexion +, knee flexion +, ankle dorsiflexion +;
internal extensor moments +).

Coordinate processing, as OpenSim's ``InverseDynamicsTool`` (opensim-core 4.x
``InverseDynamicsTool::run``, ``Storage::pad``, ``Signal::LowpassIIR``):

1. pad each coordinate by ``n // 2`` samples at both ends by reflecting and negating
   about the end value (keeps value and slope);
2. low-pass with a 3rd-order Butterworth IIR designed by the bilinear transform with
   frequency pre-warping, run forward then backward, at ``cutoff`` Hz *as given* (no
   two-pass correction), with the filter's first three outputs set to the inputs in each
   pass — :func:`opensim_lowpass`;
3. interpolate the padded, filtered coordinates with a quintic spline and take value,
   first and second derivative from it at the original times (OpenSim: ``GCVSplineSet``
   of degree 5 with zero error variance, i.e. interpolating).

Ground reaction data are used unfiltered, interpolated at the coordinate times with a
cubic spline (OpenSim: ``GCVSpline`` of degree 3, interpolating).

Differences to OpenSim
----------------------
* OpenSim resamples the padded coordinates to their smallest time step when the
  steps differ by more than machine epsilon (the 8-digit times of ``subject01_walk_IK.mot``
  trigger this), so its output times drift by up to ~1.5 µs; gaitlab keeps the file's
  times.
* The quintic interpolating spline here is scipy's not-a-knot B-spline, GCVSPL's is a
  natural spline; they differ only near the ends of the *padded* series.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from gaitlab.errors import InputError
from gaitlab.io.osim import OsimFunction, OsimModel, read_osim

#: Change of basis from OpenSim's ground (X forward, Y up, Z right) to gaitlab's lab frame
#: (X forward, Y left, Z up): ``x_gaitlab = R @ x_opensim``.
R_GAITLAB_FROM_OPENSIM = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])

#: issue 3 §6b: hip / knee / ankle moments within this RMS of OpenSim's ID result, N·m.
REFERENCE_RMS_TOLERANCE_NM = 1.0

#: Default coordinate low-pass cutoff of the OpenSim route, Hz (walk_Setup_ID.xml,
#: ``lowpass_cutoff_frequency_for_coordinates``).
OPENSIM_SETUP_CUTOFF_HZ = 6.0

def _joint_map() -> dict[str, tuple[str, float, float]]:
    from gaitlab.kinematics import OPENSIM_IK_MAP

    out = {}
    for coord, (key, sign) in OPENSIM_IK_MAP.items():
        if coord.endswith("_r"):
            # gaitlab angle = sign * coordinate; the internal extensor moment acts against the
            # flexion / dorsiflexion direction, so moment = -sign * generalized force
            out[key.split("_", 1)[1]] = (coord[:-2], sign, -sign)
    return out


#: gaitlab joint -> (OpenSim coordinate stem, angle sign, moment sign), derived from
#: :data:`gaitlab.kinematics.OPENSIM_IK_MAP` (hip_flexion + = flexion, knee_angle + = extension,
#: ankle_angle + = dorsiflexion; signs checked by forward kinematics of subject01.osim in
#: tests/test_opensim_reference.py).  Moments: internal hip extension / knee extension / ankle
#: plantarflexion +.
OPENSIM_JOINT_MAP: dict[str, tuple[str, float, float]] = _joint_map()


# ----------------------------------------------------------------------------- filtering


def _odd_pad(x: np.ndarray, pad: int) -> np.ndarray:
    """Prepend / append ``pad`` samples reflected and negated about the end values (OpenSim ``Signal::Pad``)."""
    if pad == 0:
        return x.copy()
    return np.concatenate([2.0 * x[:1] - x[pad:0:-1], x, 2.0 * x[-1:] - x[-2:-pad - 2:-1]], axis=0)


def _butter3(dt: float, cutoff: float) -> tuple[np.ndarray, np.ndarray]:
    """Numerator ``a`` and denominator ``b`` of OpenSim's 3rd-order bilinear Butterworth low-pass."""
    wa = np.tan(np.pi * cutoff * dt)  # pre-warped analog cutoff, tan(wc T / 2)
    wa2, wa3 = wa * wa, wa ** 3
    den = (wa + 1.0) * (wa2 + wa + 1.0)
    a = np.array([wa3, 3.0 * wa3, 3.0 * wa3, wa3]) / den
    b = np.array([1.0, (3.0 * wa3 + 2.0 * wa2 - 2.0 * wa - 3.0) / den,
                  (3.0 * wa3 - 2.0 * wa2 - 2.0 * wa + 3.0) / den, (wa - 1.0) * (wa2 - wa + 1.0) / den])
    return a, b


def _iir_pass(sig: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = sig.copy()  # the first three outputs are the inputs (OpenSim's start-up)
    for i in range(3, sig.shape[0]):
        out[i] = (a[0] * sig[i] + a[1] * sig[i - 1] + a[2] * sig[i - 2] + a[3] * sig[i - 3]
                  - b[1] * out[i - 1] - b[2] * out[i - 2] - b[3] * out[i - 3])
    return out


def opensim_lowpass(x: np.ndarray, dt: float, cutoff: float, *, pad: bool = True) -> np.ndarray:
    """OpenSim's coordinate filter: odd padding by ``n // 2`` + 3rd-order Butterworth forward and back.

    Parameters
    ----------
    x
        (n,) or (n, m) samples, time on axis 0 (any units).
    dt
        Sampling interval, s.
    cutoff
        Cutoff of each pass, Hz, as given (OpenSim applies no double-pass correction).
    pad
        Pad before filtering and remove the padding afterwards (OpenSim pads; ``False``
        filters ``x`` as it is).

    Returns
    -------
    Filtered samples, same shape as ``x``.
    """
    x = np.asarray(x, dtype=float)
    n = x.shape[0]
    if n < 4:
        raise ValueError(f"need at least 4 samples to filter, got {n}")
    if not 0 < cutoff < 0.5 / dt:
        raise ValueError(f"cutoff {cutoff} Hz must be in (0, {0.5 / dt}) Hz for dt {dt} s")
    p = n // 2 if pad else 0
    a, b = _butter3(dt, cutoff)
    s = _odd_pad(x, p)
    f = _iir_pass(_iir_pass(s, a, b)[::-1], a, b)[::-1]
    return f[p:p + n]


def coordinate_derivatives(t: np.ndarray, q: np.ndarray, cutoff: float | None
                           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Filter and differentiate coordinates as OpenSim's ID tool does (module docstring, steps 1–3).

    Parameters
    ----------
    t
        (n,) s, uniformly sampled (n >= 8).
    q
        (n, m) coordinates, rad or m.
    cutoff
        Low-pass cutoff, Hz, or ``None`` for no filtering.

    Returns
    -------
    q, qd, qdd : (n, m) value, first and second time derivative at ``t`` (units of ``q``
    per s⁰, s⁻¹, s⁻²).
    """
    from scipy.interpolate import make_interp_spline

    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float)
    n = q.shape[0]
    dt = float(np.mean(np.diff(t)))
    pad = n // 2
    tp, qp = _odd_pad(t, pad), _odd_pad(q, pad)
    if cutoff is not None:
        a, b = _butter3(dt, cutoff)
        qp = _iir_pass(_iir_pass(qp, a, b)[::-1], a, b)[::-1]
    spline = make_interp_spline(tp, qp, k=5, axis=0)
    return spline(t), spline(t, 1), spline(t, 2)


# ----------------------------------------------------------------------------- model


@dataclass
class OsimPinModel:
    """A Pinocchio model built from an :class:`~gaitlab.io.osim.OsimModel` (gaitlab lab frame).

    Attributes
    ----------
    model : pinocchio.Model; lengths m, masses kg, gravity (0, 0, -g) m/s².
    osim : the source model.
    coordinates : OpenSim coordinate names, model order; the columns of ``q`` everywhere here.
    dof_coordinate : (nv,) index into ``coordinates`` of the coordinate driving each Pinocchio DOF.
    dof_function : per Pinocchio DOF, ``f`` with ``q_pin = f(q_coordinate)``.
    body_joint : OpenSim body -> Pinocchio joint id it moves with.
    body_frame : OpenSim body -> Pinocchio frame id (the OpenSim body frame).
    """

    model: Any
    osim: OsimModel
    coordinates: tuple[str, ...]
    dof_coordinate: np.ndarray
    dof_function: list[OsimFunction]
    body_joint: dict[str, int]
    body_frame: dict[str, int]

    def expand(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Pinocchio states from coordinate trajectories (chain rule through the axis functions).

        Parameters
        ----------
        q, qd, qdd
            (n, n_coordinates) coordinate values (rad / m), velocities, accelerations.

        Returns
        -------
        q_pin, v_pin, a_pin : (n, nv); dfdq : (n, nv) ``f'(q)`` per DOF (for projecting forces back).
        """
        n = q.shape[0]
        nv = len(self.dof_function)
        qp, vp, ap, dfdq = (np.empty((n, nv)) for _ in range(4))
        for k, (c, f) in enumerate(zip(self.dof_coordinate, self.dof_function, strict=True)):
            x, xd, xdd = q[:, c], qd[:, c], qdd[:, c]
            d1, d2 = f.derivative(x, 1), f.derivative(x, 2)
            qp[:, k] = f.value(x)
            vp[:, k] = d1 * xd
            ap[:, k] = d1 * xdd + d2 * xd * xd
            dfdq[:, k] = d1
        return qp, vp, ap, dfdq

    def project(self, tau_pin: np.ndarray, dfdq: np.ndarray) -> np.ndarray:
        """Coordinate generalized forces ``τ_c = Σ_k f_k'(q) τ_k`` from Pinocchio DOF forces.

        Parameters
        ----------
        tau_pin, dfdq
            (n, nv) Pinocchio generalized forces (N·m / N) and ``f'(q)``.

        Returns
        -------
        (n, n_coordinates) generalized forces, N·m (rotational) / N (translational).
        """
        out = np.zeros((tau_pin.shape[0], len(self.coordinates)))
        np.add.at(out.T, self.dof_coordinate, (tau_pin * dfdq).T)
        return out


def _to_lab_rotation(r_os: np.ndarray) -> np.ndarray:
    return R_GAITLAB_FROM_OPENSIM @ r_os @ R_GAITLAB_FROM_OPENSIM.T


def build_pinocchio_model(osim: OsimModel) -> OsimPinModel:
    """Pinocchio model of an OpenSim model, joint definitions honoured (module docstring).

    Parameters
    ----------
    osim
        Parsed model (:func:`gaitlab.io.osim.read_osim`).

    Returns
    -------
    OsimPinModel
        Model in gaitlab's lab frame with one Pinocchio DOF per non-constant joint axis.
    """
    import pinocchio as pin

    R = R_GAITLAB_FROM_OPENSIM
    model = pin.Model()
    model.name = osim.name or "osim"
    model.gravity = pin.Motion(R @ osim.gravity, np.zeros(3))
    coords = tuple(osim.coordinates)
    cindex = {c: i for i, c in enumerate(coords)}
    dof_coord: list[int] = []
    dof_func: list[OsimFunction] = []
    body_joint: dict[str, int] = {"ground": 0}
    body_place: dict[str, Any] = {"ground": pin.SE3.Identity()}
    body_frame: dict[str, int] = {"ground": 0}

    def se3(rot_os: np.ndarray, trans_os: np.ndarray) -> Any:
        return pin.SE3(_to_lab_rotation(rot_os), R @ trans_os)

    for j in osim.topological_joints():
        parent_jid = body_joint[j.parent.body]
        M = body_place[j.parent.body] * se3(j.parent.rotation, j.parent.translation)
        # translations along the parent frame's axes first (they commute), then the rotations in order
        ordered = [a for a in j.axes if a.kind == "translation"] + [a for a in j.axes if a.kind == "rotation"]
        for ax in ordered:
            axis = R @ ax.axis
            f = ax.function
            if f.is_constant:
                c = float(f.value(0.0))
                if c != 0.0:
                    if ax.kind == "translation":
                        M = M * pin.SE3(np.eye(3), c * axis)
                    else:
                        M = M * pin.SE3(pin.AngleAxis(c, axis).matrix(), np.zeros(3))
                continue
            jm = (pin.JointModelPrismaticUnaligned(axis) if ax.kind == "translation"
                  else pin.JointModelRevoluteUnaligned(axis))
            parent_jid = model.addJoint(parent_jid, jm, M, f"{j.name}:{ax.name}")
            M = pin.SE3.Identity()
            dof_coord.append(cindex[ax.coordinate])
            dof_func.append(f)
        child = j.child.body
        body = osim.bodies[child]
        # child body frame relative to the last Pinocchio joint frame: M * (child offset)^-1
        place = M * se3(j.child.rotation, j.child.translation).inverse()
        inertia = pin.Inertia(body.mass, R @ body.mass_center, R @ body.inertia @ R.T)
        model.appendBodyToJoint(parent_jid, inertia, place)
        body_joint[child] = parent_jid
        body_place[child] = place
        body_frame[child] = model.addFrame(pin.Frame(child, parent_jid, 0, place, pin.FrameType.BODY))
    if model.nq != model.nv or model.nv != len(dof_func):
        raise RuntimeError("internal: expected one configuration variable per DOF")
    return OsimPinModel(model, osim, coords, np.array(dof_coord, dtype=int), dof_func, body_joint, body_frame)


# ----------------------------------------------------------------------------- dynamics


@dataclass
class AppliedLoad:
    """An external load on ``body``, all in gaitlab's lab frame.

    Attributes
    ----------
    body : OpenSim body name (e.g. ``"calcn_r"``).
    force : (n, 3) N, applied to the body.
    point : (n, 3) m, point of application (centre of pressure).
    torque : (n, 3) N·m, free torque.
    """

    body: str
    force: np.ndarray
    point: np.ndarray
    torque: np.ndarray
    name: str = ""


def generalized_forces(pm: OsimPinModel, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray,
                       loads: list[AppliedLoad] | tuple[AppliedLoad, ...] = ()) -> np.ndarray:
    """Inverse dynamics: coordinate generalized forces that produce the motion under the loads.

    Parameters
    ----------
    pm
        Model from :func:`build_pinocchio_model`.
    q, qd, qdd
        (n, n_coordinates) coordinate values, velocities, accelerations in ``pm.coordinates``
        order (rad, m; per s, per s²).
    loads
        External loads (gaitlab lab frame).

    Returns
    -------
    (n, n_coordinates) generalized forces, N·m (rotational) / N (translational), OpenSim's
    sign (a positive force accelerates its coordinate positively).
    """
    import pinocchio as pin

    qp, vp, ap, dfdq = pm.expand(q, qd, qdd)
    model = pm.model
    data = model.createData()
    n = q.shape[0]
    tau = np.empty((n, model.nv))
    for ld in loads:
        if ld.body not in pm.body_joint:
            raise KeyError(f"load {ld.name!r} on unknown body {ld.body!r}")
    zero = [pin.Force.Zero() for _ in range(model.njoints)]
    for i in range(n):
        fext = list(zero)
        if loads:
            pin.forwardKinematics(model, data, qp[i])
            for ld in loads:
                f, p, m = ld.force[i], ld.point[i], ld.torque[i]
                jid = pm.body_joint[ld.body]
                fext[jid] = fext[jid] + data.oMi[jid].actInv(pin.Force(f, m + np.cross(p, f)))
        tau[i] = pin.rnea(model, data, qp[i], vp[i], ap[i], fext)
    return pm.project(tau, dfdq)


# ----------------------------------------------------------------------------- the route


def _read_storage(path: Path) -> tuple[pd.DataFrame, dict]:
    from gaitlab.io.opensim import read_storage

    return read_storage(path)


def _columns(df: pd.DataFrame, prefix: str, path: Path, what: str) -> np.ndarray:
    names = [f"{prefix}{a}" for a in "xyz"]
    missing = [c for c in names if c not in df.columns]
    if missing:
        raise InputError(path, f"{what} columns {missing} missing; expected {names}", field=prefix)
    return df[names].to_numpy(dtype=float)


def load_external_loads(xml_path: str | os.PathLike, t: np.ndarray, data_file: str | os.PathLike | None = None
                        ) -> tuple[list[AppliedLoad], list[str]]:
    """External loads of an OpenSim ``ExternalLoads`` XML, interpolated at times ``t``, in gaitlab's frame.

    Parameters
    ----------
    xml_path
        The ExternalLoads file; its ``<datafile>`` (relative to the XML) holds the data unless
        ``data_file`` is given.
    t
        (n,) s, times at which the loads are needed (must lie inside the data's time span).

    Returns
    -------
    loads, warnings
    """
    from scipy.interpolate import CubicSpline

    from gaitlab.io.opensim import read_external_loads

    xml_path = Path(xml_path)
    forces = read_external_loads(xml_path)
    warnings: list[str] = []
    if data_file is None:
        data_file = _external_loads_datafile(xml_path)
    data_file = Path(data_file)
    df, _ = _read_storage(data_file)
    if "time" not in df.columns:
        raise InputError(data_file, "no 'time' column; expected an OpenSim storage with time", field="time")
    tt = df["time"].to_numpy(dtype=float)
    if np.any(np.diff(tt) <= 0):
        raise InputError(data_file, "time not strictly increasing; expected increasing sample times", field="time")
    if t[0] < tt[0] - 1e-9 or t[-1] > tt[-1] + 1e-9:
        raise InputError(data_file, f"loads cover {tt[0]:.4f}-{tt[-1]:.4f} s; expected them to cover the "
                         f"analysed {t[0]:.4f}-{t[-1]:.4f} s", field="time")
    loads = []
    for ef in forces:
        if ef.disabled:
            continue
        for attr in ("force_expressed_in_body", "point_expressed_in_body"):
            if getattr(ef, attr, "ground") not in ("ground", "", None):
                raise InputError(xml_path, f"{ef.name}: {attr} is {getattr(ef, attr)!r}; expected 'ground' "
                                 "(loads expressed in a body frame are not supported)", field=attr)

        def interp(prefix: str, what: str) -> np.ndarray:
            return CubicSpline(tt, _columns(df, prefix, data_file, what), axis=0)(t)

        f = interp(ef.force_identifier, "force")
        p = interp(ef.point_identifier, "point") if ef.point_identifier else np.zeros_like(f)
        m = interp(ef.torque_identifier, "torque") if ef.torque_identifier else np.zeros_like(f)
        R = R_GAITLAB_FROM_OPENSIM
        loads.append(AppliedLoad(ef.applied_to_body, f @ R.T, p @ R.T, m @ R.T, name=ef.name))
    if not loads:
        warnings.append(f"{xml_path.name}: no enabled ExternalForce")
    return loads, warnings


def _external_loads_datafile(xml_path: Path) -> Path:
    from gaitlab.io.opensim import external_loads_datafile

    name = external_loads_datafile(xml_path)
    if not name:
        raise InputError(xml_path, "no <datafile>; expected the GRF storage file name", field="datafile")
    return (xml_path.parent / name).resolve()


def run_opensim_id(coordinates_mot: str | os.PathLike, external_loads_xml: str | os.PathLike,
                   osim: str | os.PathLike | OsimModel, *, t0: float | None = None, t1: float | None = None,
                   cutoff: float | None = OPENSIM_SETUP_CUTOFF_HZ, reference_sto: str | os.PathLike | None = None
                   ) -> tuple[pd.DataFrame, dict]:
    """Inverse dynamics of an OpenSim model from IK coordinates and external loads (issue 3 §6b).

    Parameters
    ----------
    coordinates_mot
        OpenSim IK result (``.mot``; degrees when its header says ``inDegrees=yes``).
    external_loads_xml
        ``ExternalLoads`` XML naming the GRF data file and the bodies loaded.
    osim
        The ``.osim`` model (path or parsed).
    t0, t1
        Analysed time range, s (default: the whole file; ``walk_Setup_ID.xml`` uses 0–2.5 s).
    cutoff
        Coordinate low-pass cutoff, Hz, OpenSim's filter (``None``: no filtering).
    reference_sto
        Optional OpenSim ID result to compare with (RMS and r per coordinate in the results).

    Returns
    -------
    table : pandas.DataFrame
        ``time`` (s, as in the .mot), OpenSim generalized forces ``<coordinate>_moment`` (N·m)
        / ``<coordinate>_force`` (N) with OpenSim's names and signs, and gaitlab's joint
        columns ``{side}_{joint}_{angle,velocity,moment,power}`` (rad, rad/s, N·m, W;
        :func:`gaitlab_joint_table`).
    results : dict
        ``mass`` (kg, sum of the model's bodies), ``time_range``, ``cutoff_hz``, per side and
        joint peak moment (N·m and N·m/kg) and peak power, ``reference`` metrics when given,
        ``checks``, ``warnings``.
    """
    mot = Path(coordinates_mot)
    model = osim if isinstance(osim, OsimModel) else read_osim(osim)
    pm = build_pinocchio_model(model)
    df, header = _read_storage(mot)
    if "time" not in df.columns:
        raise InputError(mot, "no 'time' column; expected an OpenSim coordinates file", field="time")
    t_all = df["time"].to_numpy(dtype=float)
    warnings: list[str] = []
    if t_all.size < 8:
        raise InputError(mot, f"{t_all.size} rows; expected at least 8 samples", field="time")
    steps = np.diff(t_all)
    if np.any(steps <= 0) or np.ptp(steps) > 1e-3 * np.mean(steps):
        raise InputError(mot, "time not uniformly increasing; expected uniformly sampled coordinates", field="time")
    in_degrees = str(header.get("inDegrees", header.get("indegrees", "no"))).strip().lower() == "yes"
    q_all = np.zeros((t_all.size, len(pm.coordinates)))
    for i, c in enumerate(pm.coordinates):
        coord = model.coordinates[c]
        if c in df.columns:
            v = df[c].to_numpy(dtype=float)
            if not np.all(np.isfinite(v)):
                raise InputError(mot, "non-finite values; expected finite coordinates", field=c)
            q_all[:, i] = np.deg2rad(v) if in_degrees and coord.motion == "rotational" else v
        else:
            q_all[:, i] = coord.default
            warnings.append(f"coordinate {c} not in {mot.name}; default {coord.default} used")
    extra = [c for c in df.columns if c != "time" and c not in model.coordinates]
    if extra:
        warnings.append(f"{mot.name}: columns {extra} are not coordinates of {model.name or 'the model'}; ignored")
    rate = 1.0 / float(np.mean(steps))
    if cutoff is not None and not 0.0 < cutoff < 0.5 * rate:
        raise InputError(mot, f"cutoff {cutoff} Hz; expected 0 < cutoff < {0.5 * rate:g} Hz (half the "
                         f"{rate:g} Hz sampling rate)", field="cutoff")
    q, qd, qdd = coordinate_derivatives(t_all, q_all, cutoff)
    lo = t_all[0] if t0 is None else t0
    hi = t_all[-1] if t1 is None else t1
    sel = (t_all >= lo - 1e-9) & (t_all <= hi + 1e-9)
    if sel.sum() < 2:
        raise InputError(mot, f"time range {lo}-{hi} s selects {sel.sum()} samples; expected at least 2",
                         field="time_range")
    t = t_all[sel]
    q, qd, qdd = q[sel], qd[sel], qdd[sel]
    loads, w = load_external_loads(external_loads_xml, t)
    warnings += w
    gen = generalized_forces(pm, q, qd, qdd, loads)
    table = pd.DataFrame({"time": t})
    for i, c in enumerate(pm.coordinates):
        suffix = "_moment" if model.coordinates[c].motion == "rotational" else "_force"
        table[c + suffix] = gen[:, i]
    joints = gaitlab_joint_table(pm.coordinates, q, qd, gen)
    table = pd.concat([table, joints], axis=1)
    mass = model.total_mass
    results: dict[str, Any] = {
        "route": "opensim",
        "model": model.name,
        "mass": mass,
        "time_range": [float(t[0]), float(t[-1])],
        "frames": int(t.size),
        "cutoff_hz": cutoff,
        "filter": "OpenSim InverseDynamicsTool: odd padding n//2, 3rd-order Butterworth forward+backward, "
                  "quintic interpolating spline derivatives",
        "joints": {},
        "checks": [],
        "warnings": warnings,
        "figures": [],
        "tables": [],
    }
    for col in joints.columns:
        side, joint, qty = col.split("_", 2)
        if qty in ("moment", "power"):
            v = joints[col].to_numpy()
            entry = results["joints"].setdefault(f"{side}_{joint}", {})
            k = int(np.argmax(np.abs(v)))
            entry[f"peak_{qty}"] = float(v[k])
            if qty == "moment":
                entry["peak_moment_per_kg"] = float(v[k] / mass)
    if reference_sto is not None:
        ref = compare_with_reference(table, reference_sto)
        results["reference"] = ref
        for col, m in ref.items():
            if col.split("_")[0] in ("hip", "knee", "ankle"):
                results["checks"].append({
                    "name": f"opensim_id_rms_{col}", "measured": m["rms"], "published": None, "unit": "N·m",
                    "tolerance": REFERENCE_RMS_TOLERANCE_NM, "pass": bool(m["rms"] <= REFERENCE_RMS_TOLERANCE_NM),
                    "source": f"RMS difference to OpenSim's own ID result {Path(reference_sto).name} "
                              "(issue 3 §6b target)"})
    return table, results


def gaitlab_joint_table(coordinates: tuple[str, ...] | list[str], q: np.ndarray, qd: np.ndarray,
                        gen: np.ndarray) -> pd.DataFrame:
    """gaitlab joint columns from OpenSim coordinates and generalized forces.

    Parameters
    ----------
    coordinates
        OpenSim coordinate names (columns of the arrays).
    q, qd, gen
        (n, m) coordinate values (rad), velocities (rad/s), generalized forces (N·m).

    Returns
    -------
    DataFrame with ``{side}_{joint}_{angle,velocity,moment,power}``, side ``l``/``r``, joint
    ``hip``/``knee``/``ankle``: angle rad (hip flexion, knee flexion, ankle dorsiflexion +),
    velocity rad/s of that angle, moment N·m (internal; hip extension, knee extension, ankle
    plantarflexion +), power W = generalized force × coordinate velocity (frame-independent).
    Only joints whose coordinates are present.
    """
    idx = {c: i for i, c in enumerate(coordinates)}
    cols: dict[str, np.ndarray] = {}
    for side in ("l", "r"):
        for joint, (stem, s_angle, s_moment) in OPENSIM_JOINT_MAP.items():
            c = f"{stem}_{side}"
            if c not in idx:
                continue
            i = idx[c]
            cols[f"{side}_{joint}_angle"] = s_angle * q[:, i]
            cols[f"{side}_{joint}_velocity"] = s_angle * qd[:, i]
            cols[f"{side}_{joint}_moment"] = s_moment * gen[:, i]
            cols[f"{side}_{joint}_power"] = gen[:, i] * qd[:, i]
    return pd.DataFrame(cols)


def compare_with_reference(table: pd.DataFrame, reference_sto: str | os.PathLike
                           ) -> dict[str, dict[str, float | None]]:
    """RMS difference and correlation of each generalized force against an OpenSim ID ``.sto``.

    The reference is interpolated linearly at ``table["time"]`` (OpenSim's output times may be
    shifted by ~1 µs, see the module docstring).

    Returns
    -------
    ``{column: {"rms": N·m or N, "r": correlation (None for a constant series), "max_abs": ...,
    "ref_range": ...}}`` for every column present in both.
    """
    path = Path(reference_sto)
    ref, _ = _read_storage(path)
    if "time" not in ref.columns:
        raise InputError(path, "no 'time' column; expected an OpenSim ID result", field="time")
    tr = ref["time"].to_numpy(dtype=float)
    t = table["time"].to_numpy(dtype=float)
    out: dict[str, dict[str, float | None]] = {}
    for col in ref.columns:
        if col == "time" or col not in table.columns:
            continue
        r = np.interp(t, tr, ref[col].to_numpy(dtype=float))
        g = table[col].to_numpy(dtype=float)
        d = g - r
        out[col] = {"rms": float(np.sqrt(np.mean(d * d))), "max_abs": float(np.max(np.abs(d))),
                    "r": float(np.corrcoef(g, r)[0, 1]) if np.std(r) > 0 and np.std(g) > 0 else None,
                    "ref_range": float(np.ptp(r))}
    if not out:
        raise InputError(path, "no generalized-force column in common with the computed table; expected "
                         "<coordinate>_moment / _force columns", field="columns")
    return out


__all__ = ["R_GAITLAB_FROM_OPENSIM", "OPENSIM_SETUP_CUTOFF_HZ", "OPENSIM_JOINT_MAP", "AppliedLoad", "SagittalBridge",
           "sagittal_bridge", "sagittal_state", "knee_prescription", "opensim_generalized_forces", "comparison_figure",
           "OsimPinModel", "build_pinocchio_model", "coordinate_derivatives", "opensim_lowpass",
           "generalized_forces", "load_external_loads", "run_opensim_id", "gaitlab_joint_table",
           "compare_with_reference"]



# ----------------------------------------------------------------------------- bridge to the 7-link model


@dataclass(frozen=True)
class SagittalBridge:
    """An OpenSim planar gait model expressed as gaitlab's 7-link model (:mod:`gaitlab.model.sagittal`).

    Attributes
    ----------
    params : :class:`gaitlab.model.sagittal.BodyParameters` (thigh = femur, shank = tibia, foot =
        talus + calcaneus + toes, HAT = pelvis + torso rigid at ``lumbar_extension = 0``).
    hip_in_pelvis : (x, y) m, hip centre in the OpenSim pelvis frame (X forward, Y up).
    knee_tx, knee_ty : the knee's tibia-translation functions of ``knee_angle`` (m, femur frame).
    thigh_length : m, nominal ``-knee_ty(0)``; the model's sliding knee carries the rest.
    gravity : m/s².
    """

    params: Any
    hip_in_pelvis: tuple[float, float]
    knee_tx: OsimFunction
    knee_ty: OsimFunction
    thigh_length: float
    gravity: float


def _planar_mass(parts: list[tuple[float, np.ndarray, float]]) -> tuple[float, np.ndarray, float]:
    """Combine (mass, com (x, y), Izz about own com) in one frame -> total mass, com, Izz about it."""
    m = sum(p[0] for p in parts)
    com = sum(p[0] * p[1] for p in parts) / m
    izz = sum(p[2] + p[0] * float(np.sum((p[1] - com) ** 2)) for p in parts)
    return m, com, izz


def sagittal_bridge(osim: OsimModel) -> SagittalBridge:
    """Segment parameters of gaitlab's 7-link model from a gait10dof18musc-type ``.osim``.

    Needs bodies pelvis, femur_r, tibia_r, talus_r, calcn_r, toes_r (left mirrored; the model
    is planar and symmetric in the sagittal plane), torso optional; joints hip_r, knee_r,
    ankle_r, subtalar_r, mtp_r, back.  The OpenSim body frames map onto the 7-link segment
    frames directly (OpenSim (x, y) -> gaitlab (x, z); femur and tibia point down along -Y,
    the talus is aligned with the tibia at ankle_angle = 0, as the 7-link foot is with the
    shank), so with a sliding knee (:func:`sagittal_state`) the 7-link model reproduces the
    OpenSim kinematics of the legs exactly.

    Raises
    ------
    InputError
        When a body or joint above is missing or a joint is not planar about Z.
    """
    from gaitlab.model.sagittal import BodyParameters, Segment

    need_b = ("pelvis", "femur_r", "tibia_r", "talus_r", "calcn_r", "toes_r")
    need_j = ("hip_r", "knee_r", "ankle_r", "subtalar_r", "mtp_r")
    missing = [b for b in need_b if b not in osim.bodies] + [j for j in need_j
                                                             if j not in {x.name for x in osim.joints}]
    if missing:
        raise InputError(osim.source, f"missing {missing}; expected a gait10dof18musc-type planar model",
                         field="BodySet")
    for j in osim.joints:
        for ax in j.axes:
            if ax.kind == "rotation" and not ax.function.is_constant and not np.allclose(ax.axis, [0, 0, 1]):
                raise InputError(osim.source, f"{j.name} rotates about {ax.axis.tolist()}; expected planar "
                                 "joints about Z", field=j.name)
    B = osim.bodies

    def xy(v: np.ndarray) -> np.ndarray:
        return np.asarray(v, dtype=float)[:2]

    def seg(name: str) -> tuple[float, np.ndarray, float]:
        return B[name].mass, xy(B[name].mass_center), float(B[name].inertia[2, 2])

    knee = osim.joint("knee_r")
    tx = next(a for a in knee.axes if a.name == "translation1").function
    ty = next(a for a in knee.axes if a.name == "translation2").function
    if not np.allclose(knee.parent.translation, 0) or not np.allclose(knee.child.translation, 0):
        raise InputError(osim.source, "knee_r offset frames not at the body origins; expected the "
                         "gait10dof18musc knee", field="knee_r")
    L_thigh = -float(ty.value(0.0))
    ankle = osim.joint("ankle_r")
    L_shank = -float(ankle.parent.translation[1])
    # foot: talus + calcaneus + toes in the talus frame (origin = ankle centre)
    sub = osim.joint("subtalar_r").parent.translation[:2]
    mtp = osim.joint("mtp_r").parent.translation[:2]
    m_f, c_f, i_f = _planar_mass([seg("talus_r"), (B["calcn_r"].mass, sub + xy(B["calcn_r"].mass_center),
                                                   float(B["calcn_r"].inertia[2, 2])),
                                  (B["toes_r"].mass, sub + mtp + xy(B["toes_r"].mass_center),
                                   float(B["toes_r"].inertia[2, 2]))])
    hip = osim.joint("hip_r").parent.translation[:2]
    parts = [seg("pelvis")]
    if "torso" in B and "back" in {x.name for x in osim.joints}:
        back = osim.joint("back").parent.translation[:2]
        parts.append((B["torso"].mass, back + xy(B["torso"].mass_center), float(B["torso"].inertia[2, 2])))
    m_h, c_h, i_h = _planar_mass(parts)
    m_t, c_t, i_t = seg("femur_r")
    m_s, c_s, i_s = seg("tibia_r")
    params = BodyParameters(
        body_mass=osim.total_mass,
        hat=Segment(m_h, float(np.hypot(*(c_h - hip))), c_h - hip, i_h),
        thigh=Segment(m_t, L_thigh, c_t, i_t),
        shank=Segment(m_s, L_shank, c_s, i_s),
        foot=Segment(m_f, float(np.hypot(*mtp)), c_f, i_f))
    return SagittalBridge(params=params, hip_in_pelvis=(float(hip[0]), float(hip[1])), knee_tx=tx, knee_ty=ty,
                          thigh_length=L_thigh, gravity=float(-osim.gravity[1]))


def sagittal_state(bridge: SagittalBridge, model: Any, coordinates: tuple[str, ...] | list[str], q: np.ndarray,
                   qd: np.ndarray, qdd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """7-link ``q, qd, qdd`` (model order) from OpenSim coordinate trajectories (chain rule throughout).

    Parameters
    ----------
    bridge
        :func:`sagittal_bridge` of the model.
    model
        :class:`gaitlab.model.sagittal.SagittalModel` built from ``bridge.params`` with
        ``sliding=("knee",)`` (or none: then the knee translation is ignored).
    coordinates
        OpenSim names of the columns of ``q``.
    q, qd, qdd
        (n, m) rad / m and derivatives (e.g. :func:`coordinate_derivatives`).

    Returns
    -------
    (n, nq) each: base x, z (m; the hip centre), pitch = -pelvis_tilt, hip = hip_flexion, knee =
    -knee_angle, ankle = ankle_angle, knee translations (m, thigh frame) and their derivatives.
    """
    idx = {c: i for i, c in enumerate(coordinates)}

    def col(name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        i = idx[name]
        return q[:, i], qd[:, i], qdd[:, i]

    n = q.shape[0]
    Q, V, A = (np.zeros((n, model.nq)) for _ in range(3))
    tilt, tilt_d, tilt_dd = col("pelvis_tilt")
    tx, txd, txdd = col("pelvis_tx")
    ty, tyd, tydd = col("pelvis_ty")
    hx, hy = bridge.hip_in_pelvis
    c, s = np.cos(tilt), np.sin(tilt)
    # hip centre = pelvis origin + Rz(tilt) (hx, hy) in OpenSim's forward-up plane
    px, px1, px2 = c * hx - s * hy, -s * hx - c * hy, -c * hx + s * hy
    pz, pz1, pz2 = s * hx + c * hy, c * hx - s * hy, -s * hx - c * hy
    base = {"base_x": (tx + px, txd + px1 * tilt_d, txdd + px1 * tilt_dd + px2 * tilt_d ** 2),
            "base_z": (ty + pz, tyd + pz1 * tilt_d, tydd + pz1 * tilt_dd + pz2 * tilt_d ** 2),
            "pitch": (-tilt, -tilt_d, -tilt_dd)}
    for k, (a, b, cc) in base.items():
        j = model.index(k)
        Q[:, j], V[:, j], A[:, j] = a, b, cc
    for side in model.legs:
        sx = side[0]
        for joint, (stem, sign, _) in OPENSIM_JOINT_MAP.items():
            a, b, cc = col(f"{stem}_{sx}")
            j = model.index(f"{sx}_{joint}")
            Q[:, j], V[:, j], A[:, j] = sign * a, sign * b, sign * cc
        if "knee" in model.sliding:
            th, thd, thdd = col(f"knee_angle_{sx}")
            for name, f, off in (("tx", bridge.knee_tx, 0.0), ("tz", bridge.knee_ty, bridge.thigh_length)):
                d1, d2 = f.derivative(th, 1), f.derivative(th, 2)
                j = model.index(f"{sx}_knee_{name}")
                Q[:, j] = f.value(th) + off
                V[:, j] = d1 * thd
                A[:, j] = d1 * thdd + d2 * thd ** 2
    return Q, V, A


def knee_prescription(bridge: SagittalBridge, model: Any, knee_angle: Mapping[str, np.ndarray]
                      ) -> dict[str, dict[str, np.ndarray]]:
    """``prescribed`` of :func:`gaitlab.dynamics.inverse_dynamics` for the spline-driven knee translations.

    gaitlab's knee coordinate is ``-knee_angle``, so d t / d knee = -f'(knee_angle) for each translation
    function f (m/rad).  With it :attr:`gaitlab.dynamics.IDResult.moment` of the knee is OpenSim's projected
    knee generalized force (extensor + equals OpenSim's ``knee_angle`` moment sign).

    Parameters
    ----------
    knee_angle
        side letter (``"l"``/``"r"``) -> (n,) OpenSim knee_angle, rad.
    """
    out: dict[str, dict[str, np.ndarray]] = {}
    if "knee" not in model.sliding:
        return out
    for side in model.legs:
        sx = side[0]
        th = np.asarray(knee_angle[sx], dtype=float)
        out[f"{sx}_knee"] = {f"{sx}_knee_tx": -bridge.knee_tx.derivative(th),
                             f"{sx}_knee_tz": -bridge.knee_ty.derivative(th)}
    return out


def opensim_generalized_forces(bridge: SagittalBridge, model: Any, tau: np.ndarray,
                               knee_angle: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """OpenSim-convention generalized forces of hip / knee / ankle from the 7-link model's ``tau``.

    With the knee's tibia translations prescribed by the knee angle, the OpenSim knee force is the
    virtual-work projection ``τ_knee_angle = -τ_knee + τ_tx dtx/dθ + τ_tz dty/dθ`` (gaitlab's knee
    coordinate is ``-knee_angle``); hip and ankle are the 7-link forces unchanged.

    Parameters
    ----------
    bridge, model
        As for :func:`sagittal_state`.
    tau
        (n, nq) generalized forces of the 7-link model (``IDResult.tau``), N·m / N.
    knee_angle
        side letter (``"l"``/``"r"``) -> (n,) OpenSim knee_angle, rad.

    Returns
    -------
    ``{"hip_flexion_r_moment": (n,), "knee_angle_r_moment": ..., "ankle_angle_r_moment": ...}``, N·m,
    named and signed as OpenSim's ID output.
    """
    out = {}
    for side in model.legs:
        sx = side[0]
        out[f"hip_flexion_{sx}_moment"] = tau[:, model.index(f"{sx}_hip")].copy()
        out[f"ankle_angle_{sx}_moment"] = tau[:, model.index(f"{sx}_ankle")].copy()
        knee = -tau[:, model.index(f"{sx}_knee")]
        if "knee" in model.sliding:
            th = np.asarray(knee_angle[sx], dtype=float)
            knee = (knee + tau[:, model.index(f"{sx}_knee_tx")] * bridge.knee_tx.derivative(th)
                    + tau[:, model.index(f"{sx}_knee_tz")] * bridge.knee_ty.derivative(th))
        out[f"knee_angle_{sx}_moment"] = knee
    return out


def comparison_figure(table: pd.DataFrame, reference_sto: str | os.PathLike) -> Any:
    """Figure of gaitlab's hip / knee / ankle moments against an OpenSim ID ``.sto``.

    Parameters
    ----------
    table
        :func:`run_opensim_id`'s table.
    reference_sto
        OpenSim's ID result for the same trial.

    Returns
    -------
    matplotlib Figure (Agg): one panel per joint, both sides, internal extensor moments +
    (N·m) against time (s); gaitlab solid, OpenSim dashed; RMS difference in each legend.
    Save it with :func:`gaitlab.io.atomic.save_figure`.
    """
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    path = Path(reference_sto)
    ref, _ = _read_storage(path)
    t = table["time"].to_numpy(dtype=float)
    fig = Figure(figsize=(7.0, 8.0), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    names = {"hip": "hip extension", "knee": "knee extension", "ankle": "ankle plantarflexion"}
    colours = {"l": "tab:blue", "r": "tab:red"}
    for ax, (joint, (stem, _, s_moment)) in zip(axes, OPENSIM_JOINT_MAP.items(), strict=True):
        for side in ("l", "r"):
            col = f"{side}_{joint}_moment"
            ref_col = f"{stem}_{side}_moment"
            if col not in table.columns or ref_col not in ref.columns:
                continue
            r = s_moment * np.interp(t, ref["time"].to_numpy(dtype=float), ref[ref_col].to_numpy(dtype=float))
            g = table[col].to_numpy(dtype=float)
            rms = float(np.sqrt(np.mean((g - r) ** 2)))
            ax.plot(t, g, color=colours[side], lw=1.6, label=f"{side} gaitlab (RMS diff {rms:.1e} N·m)")
            ax.plot(t, r, color="k", lw=1.0, ls="--", label="OpenSim ID (dashed)" if side == "l" else None)
        ax.axhline(0.0, color="0.7", lw=0.6)
        ax.set_ylabel(f"{names[joint]}\nmoment (N·m)")
        ax.legend(fontsize=8, loc="best")
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(f"OpenSim route vs {path.name}")
    return fig
