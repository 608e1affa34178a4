"""The sagittal 7-link body model, built in code as a Pinocchio model.

Topology (Robotica 2023 §6.1, Fig. 24): a planar floating base at the pelvis (prismatic X,
prismatic Z, revolute pitch), the HAT (head-arms-trunk) link on it, and per leg a thigh,
shank and foot joined by revolute hip, knee and ankle joints: 7 links, 9 DOF with both legs.

Frames and conventions
----------------------
* Lab frame: X = progression, Z = up, Y = left (the model moves in the X-Z plane and every
  revolute axis is parallel to Y).  All positions m, angles rad.
* Coordinates ``q`` (and ``v = dq/dt``, same order; ``nq == nv``), with both legs::

      [base_x, base_z, pitch, l_hip, l_knee, l_ankle, r_hip, r_knee, r_ankle]

  (exact names in :attr:`SagittalModel.coordinate_names`).  ``base_x``, ``base_z``: lab
  position of the pelvis point (the hip joint centre projected on the sagittal plane), m.
  ``pitch``: rotation of the HAT/pelvis frame about +Y, rad — positive leans the trunk forward.
* gaitlab sign conventions are built into the joint axes: **hip flexion +** (hip axis = -Y),
  **knee flexion +** (knee axis = +Y), **ankle dorsiflexion +** (ankle axis = -Y).  Hence the
  Pinocchio generalised force ``tau`` of a joint is the flexor / dorsiflexor moment on the
  distal segment, and the internal extensor moment of gaitlab is ``-tau``
  (see :mod:`gaitlab.dynamics`).
* Neutral pose (``q = 0``): HAT pointing up (+Z), thigh and shank pointing down (-Z), foot
  pointing forward (+X).  Segment frames: origin at the proximal joint; thigh and shank COM
  at ``(0, -c)``, HAT COM at ``(0, +c)``, foot COM anywhere ``(x, z)`` in the foot frame.
* A world angle ``theta`` of a segment frame is its rotation about +Y: a vector ``(x, z)`` in
  the segment frame is ``(x cos θ + z sin θ, -x sin θ + z cos θ)`` in the lab.
  ``θ_thigh = pitch - q_hip``, ``θ_shank = θ_thigh + q_knee``, ``θ_foot = θ_shank - q_ankle``.

Optional *sliding* joints: ``build_model(..., sliding=("knee", "ankle"))`` inserts two massless
prismatic joints (``{s}_{joint}_tx``, ``{s}_{joint}_tz``: translation of the joint centre along
the parent segment frame's X and Z axes, m) before the knee and/or ankle; ``"hip"`` puts each side's
hip centre at its own place in the HAT / pelvis frame (translations from the pelvis point, which is
then the mean of the two hips) instead of both at the pelvis point.  They carry measured
or prescribed joint-centre motion — marker-defined segments whose length changes by skin motion
(leg2d), or OpenSim knees whose tibia translates with knee angle — and their generalised forces
are the joint reaction force components along those axes.

Optional *COM sliders* (``com_follows_length=True``): each segment's body rides on massless prismatic
joints branching from its joint (``{s}_thigh_com_tz``, ``{s}_shank_com_tz``, ``{s}_foot_com_tx/_tz``), so
its COM can follow the measured one (marker-defined segments, leg2d) at constant inertia.

Pinocchio gotcha: ``model.addJoint`` creates no frames; joint frames are added (``addJointFrame``)
before body frames (``addBodyFrame``) so frame ids are stable.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from gaitlab.errors import InputError
from gaitlab.gravity import GRAVITY
from gaitlab.signal import unwrap

SIDES = ("left", "right")
JOINTS = ("hip", "knee", "ankle")
#: Sign of each revolute axis relative to lab +Y (chosen so positive q follows gaitlab's conventions).
AXIS_SIGN = {"pitch": 1.0, "hip": -1.0, "knee": 1.0, "ankle": -1.0}
BASE_COORDINATES = ("base_x", "base_z", "pitch")


@dataclass(frozen=True)
class Segment:
    """Inertial parameters of one rigid segment in its own frame.

    Attributes
    ----------
    mass : kg.
    length : m, proximal to distal joint (foot: the length its radius of gyration refers to).
    com : (2,) m, centre of mass ``(x, z)`` in the segment frame (origin at the proximal joint).
    inertia : kg·m², moment of inertia about the COM, about the Y axis.
    """

    mass: float
    length: float
    com: np.ndarray
    inertia: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "com", np.asarray(self.com, dtype=float).reshape(2))

    def to_dict(self) -> dict[str, Any]:
        return {"mass": self.mass, "length": self.length, "com": self.com.tolist(), "inertia": self.inertia}


@dataclass(frozen=True)
class BodyParameters:
    """Segment parameters of one subject.

    ``thigh``, ``shank`` and ``foot`` apply to both legs unless ``side_overrides`` replaces a
    segment of one side (``{"left": {"shank": Segment(...)}}``, e.g. a prosthesis).
    """

    body_mass: float
    hat: Segment
    thigh: Segment
    shank: Segment
    foot: Segment
    side_overrides: Mapping[str, Mapping[str, Segment]] = field(default_factory=dict)

    def segment(self, side: str, name: str) -> Segment:
        """Segment ``name`` (thigh/shank/foot) of ``side`` (left/right), or ``hat``."""
        if name == "hat":
            return self.hat
        return self.side_overrides.get(side, {}).get(name, getattr(self, name))

    def with_segment(self, side: str, name: str, segment: Segment) -> BodyParameters:
        """A copy with one side's segment replaced (never modifies ``self``)."""
        over = {s: dict(v) for s, v in self.side_overrides.items()}
        over.setdefault(side, {})[name] = segment
        return replace(self, side_overrides=over)

    @property
    def model_mass(self) -> float:
        """Sum of the segment masses of both legs and the HAT, kg."""
        return self.hat.mass + sum(self.segment(s, n).mass for s in SIDES for n in ("thigh", "shank", "foot"))

    def to_dict(self) -> dict[str, Any]:
        return {"body_mass": self.body_mass,
                "segments": {f"{s}_{n}": self.segment(s, n).to_dict() for s in SIDES
                             for n in ("thigh", "shank", "foot")} | {"hat": self.hat.to_dict()}}


@dataclass
class SagittalModel:
    """A built model: the constant description (Pinocchio ``model``) plus gaitlab's index maps.

    Attributes
    ----------
    params : the segment parameters it was built from.
    legs : the legs present, subset of ("left", "right") in that order.
    sliding : joints preceded by prismatic translations (subset of ("knee", "ankle")).
    pin_model : ``pinocchio.Model``.
    coordinate_names : names of q / v entries in order.
    """

    params: BodyParameters
    legs: tuple[str, ...]
    sliding: tuple[str, ...]
    pin_model: Any
    coordinate_names: tuple[str, ...]
    gravity: float = GRAVITY
    com_follows_length: bool = False

    @property
    def nq(self) -> int:
        return len(self.coordinate_names)

    def index(self, name: str) -> int:
        """Position of coordinate ``name`` in q / v."""
        try:
            return self.coordinate_names.index(name)
        except ValueError:
            raise KeyError(f"no coordinate {name!r}; have {self.coordinate_names}") from None

    def joint_coordinate(self, side: str, joint: str) -> str:
        return f"{side[0]}_{joint}"

    # ------------------------------------------------------------------ packing
    def pack(self, base: np.ndarray, angles: Mapping[str, np.ndarray],
             translations: Mapping[str, np.ndarray] | None = None) -> np.ndarray:
        """Assemble ``q`` (n, nq) from base coordinates and joint angles.

        Parameters
        ----------
        base
            (n, 3): ``base_x`` m, ``base_z`` m, ``pitch`` rad (lab frame).
        angles
            ``{"l_hip": (n,), ...}`` rad, gaitlab conventions; every joint of every leg present.
        translations
            ``{"l_knee_tx": (n,), ...}`` m for sliding joints (missing ones are 0).
        """
        base = np.asarray(base, dtype=float)
        if base.ndim != 2 or base.shape[1] != 3:
            raise ValueError(f"base must be (n, 3) [x, z, pitch]; got {base.shape}")
        n = base.shape[0]
        q = np.zeros((n, self.nq))
        q[:, :3] = base
        translations = translations or {}
        for i, name in enumerate(self.coordinate_names[3:], start=3):
            if name.endswith(("_tx", "_tz")):
                if name in translations:
                    q[:, i] = np.asarray(translations[name], dtype=float)
            else:
                if name not in angles:
                    raise KeyError(f"missing joint angle {name!r}")
                q[:, i] = np.asarray(angles[name], dtype=float)
        return q

    # ------------------------------------------------------------------ kinematics
    def forward_kinematics(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """Vectorised planar forward kinematics.

        Parameters
        ----------
        q
            (n, nq) coordinates (see module docstring).

        Returns
        -------
        dict
            ``"pelvis"``, ``"{s}_hip"``, ``"{s}_knee"``, ``"{s}_ankle"`` (s = l/r): (n, 2) joint centres
            ``(x, z)`` in the lab, m (the hips are at ``"pelvis"`` unless the hips slide); ``"hat_com"``,
            ``"{s}_{segment}_com"``: (n, 2) m; ``"theta_hat"``, ``"theta_{s}_{segment}"``: (n,)
            world angle of each segment frame about +Y, rad.
        """
        q = np.atleast_2d(np.asarray(q, dtype=float))
        p = self.params
        out: dict[str, np.ndarray] = {}
        pelvis = q[:, 0:2]
        pitch = q[:, 2]
        out["pelvis"] = pelvis
        out["theta_hat"] = pitch
        out["hat_com"] = pelvis + rotate(pitch, p.hat.com)
        for side in self.legs:
            s = side[0]
            hip = pelvis + self._distal(q, side, "hip", pitch)
            th_thigh = pitch + AXIS_SIGN["hip"] * q[:, self.index(f"{s}_hip")]
            knee = hip + rotate(th_thigh, self._offset(q, side, "knee"))
            th_shank = th_thigh + AXIS_SIGN["knee"] * q[:, self.index(f"{s}_knee")]
            ankle = knee + rotate(th_shank, self._offset(q, side, "ankle"))
            th_foot = th_shank + AXIS_SIGN["ankle"] * q[:, self.index(f"{s}_ankle")]
            out[f"{s}_hip"], out[f"{s}_knee"], out[f"{s}_ankle"] = hip, knee, ankle
            for seg, origin, th in (("thigh", hip, th_thigh), ("shank", knee, th_shank), ("foot", ankle, th_foot)):
                out[f"theta_{s}_{seg}"] = th
                com = np.broadcast_to(p.segment(side, seg).com, (q.shape[0], 2)).copy()
                for k, ax in (("tx", 0), ("tz", 1)):
                    name = f"{s}_{seg}_com_{k}"
                    if name in self.coordinate_names:
                        com[:, ax] += q[:, self.index(name)]
                out[f"{s}_{seg}_com"] = origin + rotate(th, com)
        return out

    def _offset(self, q: np.ndarray, side: str, joint: str) -> np.ndarray:
        """(n, 2) position of ``joint`` in its parent segment frame (nominal + sliding translation).

        The hip's parent is the HAT / pelvis frame (origin the pelvis point, nominal offset 0)."""
        parent = {"hip": "hat", "knee": "thigh", "ankle": "shank"}[joint]
        nominal = np.array([0.0, 0.0 if joint == "hip" else -self.params.segment(side, parent).length])
        off = np.broadcast_to(nominal, (q.shape[0], 2)).copy()
        if joint in self.sliding:
            s = side[0]
            off[:, 0] += q[:, self.index(f"{s}_{joint}_tx")]
            off[:, 1] += q[:, self.index(f"{s}_{joint}_tz")]
        return off

    def _distal(self, q: np.ndarray, side: str, joint: str, theta: np.ndarray) -> np.ndarray:
        """(n, 2) lab vector from the parent's joint to ``joint``: ``rotate(theta, _offset(...))``."""
        if joint in self.sliding:
            return rotate(theta, self._offset(q, side, joint))
        if joint == "hip":
            return np.zeros((q.shape[0], 2))
        length = self.params.segment(side, "thigh" if joint == "knee" else "shank").length
        return np.column_stack([-length * np.sin(theta), -length * np.cos(theta)])  # rotate() of (0, -length)

    def joint_centres(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """Lean forward kinematics: pelvis / knee / ankle centres (n, 2) m and thigh / shank angles (n,) rad.

        Keys ``"pelvis"``, ``"{s}_hip"`` (= ``"pelvis"`` unless the hips slide), ``"{s}_knee"``, ``"{s}_ankle"``,
        ``"theta_{s}_thigh"``, ``"theta_{s}_shank"`` (what the Jacobian-transpose of a foot load needs; no COMs).
        """
        q = np.atleast_2d(np.asarray(q, dtype=float))
        out = {"pelvis": q[:, 0:2]}
        pitch = q[:, 2]
        for side in self.legs:
            s = side[0]
            th_t = pitch + AXIS_SIGN["hip"] * q[:, self.index(f"{s}_hip")]
            th_s = th_t + AXIS_SIGN["knee"] * q[:, self.index(f"{s}_knee")]
            hip = q[:, 0:2] + self._distal(q, side, "hip", pitch) if "hip" in self.sliding else q[:, 0:2]
            knee = hip + self._distal(q, side, "knee", th_t)
            out[f"{s}_hip"], out[f"{s}_knee"] = hip, knee
            out[f"{s}_ankle"] = knee + self._distal(q, side, "ankle", th_s)
            out[f"theta_{s}_thigh"], out[f"theta_{s}_shank"] = th_t, th_s
        return out

    def generalized_load(self, q: np.ndarray, side: str, force: np.ndarray, moment: np.ndarray,
                         fk: dict[str, np.ndarray] | None = None, subtract_from: np.ndarray | None = None
                         ) -> np.ndarray:
        """Generalised force ``J^T w`` of an external planar load on one foot, batched.

        Parameters
        ----------
        q
            (n, nq) coordinates.
        side
            "left" / "right": the foot the load acts on.
        force
            (n, 2) N, ``(Fx, Fz)`` applied to the foot, lab frame.
        moment
            (n,) N·m, moment of the load about the lab +Y axis through the lab origin.

        Returns
        -------
        (n, nv) generalised force (N for prismatic, N·m for revolute coordinates).

        ``fk``: optional precomputed :meth:`joint_centres` (or :meth:`forward_kinematics`) of ``q``.
        ``subtract_from``: optional (n, nv) array; the load's generalised force is subtracted from it in
        place (only the columns the load reaches are touched) and it is returned.
        """
        q = np.atleast_2d(np.asarray(q, dtype=float))
        F = np.asarray(force, dtype=float)
        M = np.asarray(moment, dtype=float)
        if fk is None:
            fk = self.joint_centres(q)
        n = q.shape[0]
        fx, fz = F[:, 0], F[:, 1]

        def about(point: np.ndarray) -> np.ndarray:  # Y moment of the load about a lab point
            return M - (point[:, 1] * fx - point[:, 0] * fz)

        s = side[0]
        about_pelvis = about(fk["pelvis"])
        cols: list[tuple[int, np.ndarray]] = [(0, fx), (1, fz), (2, about_pelvis)]
        hip = "hip" in self.sliding
        for joint, parent in (("hip", "hat"), ("knee", "thigh"), ("ankle", "shank")):
            if joint == "hip" and not hip:
                cols.append((self.index(f"{s}_hip"), AXIS_SIGN["hip"] * about_pelvis))
                continue
            if joint in self.sliding:
                th = q[:, 2] if joint == "hip" else fk[f"theta_{s}_{parent}"]
                c, sn = np.cos(th), np.sin(th)
                cols.append((self.index(f"{s}_{joint}_tx"), c * fx - sn * fz))
                cols.append((self.index(f"{s}_{joint}_tz"), sn * fx + c * fz))
            cols.append((self.index(f"{s}_{joint}"), AXIS_SIGN[joint] * about(fk[f"{s}_{joint}"])))
        if subtract_from is not None:
            for k, col in cols:
                subtract_from[:, k] -= col
            return subtract_from
        tau = np.zeros((n, self.nq))
        for k, col in cols:
            tau[:, k] = col
        return tau


def rotate(theta: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate segment-frame vectors ``v`` ((2,) or (n, 2), (x, z)) by world angles ``theta`` (n,) about +Y."""
    theta = np.asarray(theta, dtype=float)
    v = np.asarray(v, dtype=float)
    c, s = np.cos(theta), np.sin(theta)
    x, z = (v[..., 0], v[..., 1])
    return np.stack([x * c + z * s, -x * s + z * c], axis=-1)


#: Rotation by π about Z: a frame in which Pinocchio's fast ``JointModelRY`` turns about the lab's -Y.
_FLIP = np.diag([-1.0, -1.0, 1.0])


def _inertia(seg: Segment, flipped: bool = False):
    """Pinocchio inertia of a segment, COM ``(x, 0, z)`` of its frame (or ``(-x, 0, z)`` in a flipped frame)."""
    import pinocchio as pin

    lever = np.array([-seg.com[0] if flipped else seg.com[0], 0.0, seg.com[1]])
    # isotropic rotational inertia: only Iyy matters in the plane, and it keeps omega x I omega = 0
    return pin.Inertia(seg.mass, lever, np.eye(3) * seg.inertia)


def build_model(params: BodyParameters, legs: tuple[str, ...] = SIDES,
                sliding: tuple[str, ...] = (), gravity: float = GRAVITY,
                com_follows_length: bool = False) -> SagittalModel:
    """Build the Pinocchio model of the sagittal chain.

    Parameters
    ----------
    params
        Segment parameters (:func:`gaitlab.model.anthropometry.segment_parameters`).
    legs
        Legs to include, e.g. ``("right",)`` for single-leg data (leg2d).  The leg moments do
        not depend on the other leg (Pinocchio's RNEA solves each leg bottom-up from the foot);
        only the base residual needs both legs.
    sliding
        Joints preceded by prismatic translations (see module docstring).
    gravity
        m/s², along -Z.
    com_follows_length
        Marker-defined (non-rigid) segments as in leg2d: each segment's mass and inertia ride on
        massless prismatic *COM sliders* branching from its joint (``{s}_thigh_com_tz``,
        ``{s}_shank_com_tz`` along the segment axis, ``{s}_foot_com_tx`` / ``_tz`` in the foot frame),
        so the COM can follow its measured position (a fixed fraction of the instantaneous thigh /
        shank length, the heel–MT5 midpoint of the foot) while the inertia about the COM stays
        constant.  The thigh / shank sliders need the segment's COM on its axis (``com = (0, z)``).
        Default ``False``: rigid segments, the COM fixed in the segment frame.

    Returns
    -------
    SagittalModel
    """
    import pinocchio as pin

    legs = tuple(s for s in SIDES if s in legs)
    if not legs:
        raise InputError(None, f"legs {legs!r}; expected at least one of {SIDES}", field="legs")
    bad = set(sliding) - {"hip", "knee", "ankle"}
    if bad:
        raise InputError(None, f"sliding joints {sorted(bad)}; expected hip, knee and / or ankle", field="sliding")
    for side in SIDES:
        for name in ("hat", "thigh", "shank", "foot"):
            seg = params.segment(side, name)
            if not (seg.mass > 0 and seg.inertia >= 0 and seg.length > 0 and np.all(np.isfinite(seg.com))):
                raise InputError(None, f"segment {side} {name}: {seg}; expected mass > 0, length > 0, "
                                 "inertia >= 0 and a finite COM", field=name)
    m = pin.Model()
    m.gravity = pin.Motion(np.array([0.0, 0.0, -gravity]), np.zeros(3))
    names: list[str] = []
    eye = pin.SE3.Identity()
    # Revolute joints about -Y (AXIS_SIGN -1) are JointModelRY in a joint frame turned by π about Z
    # (~10 % faster RNEA than JointModelRevoluteUnaligned); ``flipped[jid]`` records it.  Placements
    # and COMs below are given in lab-oriented segment coordinates and converted here; body frames
    # are placed back in the lab orientation, so frame placements and q keep their meaning.
    flipped = {0: False}
    flip_se3 = pin.SE3(_FLIP, np.zeros(3))

    def add(parent: int, jmodel: Any, offset: np.ndarray | None, name: str, seg: Segment | None, body: str,
            flip: bool = False) -> int:
        t = np.zeros(3) if offset is None else np.asarray(offset, dtype=float)
        if flipped[parent]:
            t = _FLIP @ t
        rot = _FLIP if flipped[parent] != flip else np.eye(3)
        jid = m.addJoint(parent, jmodel, pin.SE3(rot, t), name)
        flipped[jid] = flip
        fid = m.addJointFrame(jid, -1)
        if seg is not None:
            m.appendBodyToJoint(jid, _inertia(seg, flip), eye)
            m.addBodyFrame(body, jid, flip_se3 if flip else eye, fid)
        names.append(name)
        return jid

    def revolute(sign: float) -> tuple[Any, bool]:
        return pin.JointModelRY(), sign < 0

    j = add(0, pin.JointModelPX(), None, "base_x", None, "")
    j = add(j, pin.JointModelPZ(), None, "base_z", None, "")
    pelvis = add(j, pin.JointModelRY(), None, "pitch", params.hat, "hat")
    for side in legs:
        s = side[0]
        segs = {n: params.segment(side, n) for n in ("thigh", "shank", "foot")}
        if com_follows_length:
            for n in ("thigh", "shank"):
                if abs(segs[n].com[0]) > 1e-12:
                    raise InputError(None, f"{side} {n} COM {segs[n].com.tolist()} m: a length-following COM "
                                     "needs the COM on the segment axis (0, z)", field="com")

        def body(jid: int, name: str, s: str = s, segs: dict = segs) -> None:
            """The segment's body: on the joint (rigid) or on COM sliders branching from it."""
            seg = segs[name]
            if not com_follows_length:
                flip = flipped[jid]
                m.appendBodyToJoint(jid, _inertia(seg, flip), eye)
                m.addBodyFrame(f"{s}_{name}", jid, flip_se3 if flip else eye, m.getFrameId(m.names[jid]))
                return
            at_com = np.array([seg.com[0], 0.0, seg.com[1]])
            centred = Segment(mass=seg.mass, length=seg.length, com=np.zeros(2), inertia=seg.inertia)
            if name == "foot":
                j1 = add(jid, pin.JointModelPX(), at_com, f"{s}_foot_com_tx", None, "")
                add(j1, pin.JointModelPZ(), None, f"{s}_foot_com_tz", centred, f"{s}_foot")
            else:
                add(jid, pin.JointModelPZ(), at_com, f"{s}_{name}_com_tz", centred, f"{s}_{name}")

        parent_jid = pelvis
        if "hip" in sliding:  # the side's hip centre in the HAT / pelvis frame
            parent_jid = add(pelvis, pin.JointModelPX(), None, f"{s}_hip_tx", None, "")
            parent_jid = add(parent_jid, pin.JointModelPZ(), None, f"{s}_hip_tz", None, "")
        jm, flip = revolute(AXIS_SIGN["hip"])
        jid = add(parent_jid, jm, None, f"{s}_hip", None, "", flip)
        body(jid, "thigh")
        for joint, parent, child in (("knee", "thigh", "shank"), ("ankle", "shank", "foot")):
            offset: np.ndarray | None = np.array([0.0, 0.0, -segs[parent].length])
            if joint in sliding:
                jid = add(jid, pin.JointModelPX(), offset, f"{s}_{joint}_tx", None, "")
                jid = add(jid, pin.JointModelPZ(), None, f"{s}_{joint}_tz", None, "")
                offset = None
            jm, flip = revolute(AXIS_SIGN[joint])
            jid = add(jid, jm, offset, f"{s}_{joint}", None, "", flip)
            body(jid, child)
    if m.nq != len(names) or m.nv != len(names):
        raise RuntimeError(f"model has nq={m.nq}, nv={m.nv}; expected {len(names)}")
    return SagittalModel(params=params, legs=legs, sliding=tuple(sliding), pin_model=m,
                         coordinate_names=tuple(names), gravity=gravity, com_follows_length=com_follows_length)


def to_urdf(params: BodyParameters, legs: tuple[str, ...] = SIDES, name: str = "gaitlab_sagittal") -> str:
    """URDF text of the rigid model (no sliding joints).

    The planar base becomes prismatic ``base_x``, ``base_z`` and revolute ``pitch`` joints from a
    massless ``world`` link through massless ``base_x_link`` / ``base_z_link``; revolute axes are
    written with their gaitlab signs (hip and ankle ``0 -1 0``, knee and pitch ``0 1 0``), so
    ``pinocchio.buildModelFromXML(to_urdf(p))`` reproduces :func:`build_model` (tested).
    Joint limits are not modelled (``limit`` is required by URDF for revolute joints; wide
    limits ±π and zero effort/velocity caps are written as "unbounded").
    """
    def f(x: float) -> str:
        return repr(float(x))

    def inertial(seg: Segment) -> str:
        i = f(seg.inertia)
        return (f'<inertial><origin xyz="{f(seg.com[0])} 0 {f(seg.com[1])}" rpy="0 0 0"/>'
                f'<mass value="{f(seg.mass)}"/><inertia ixx="{i}" ixy="0" ixz="0" iyy="{i}" iyz="0" '
                f'izz="{i}"/></inertial>')

    def joint(jname: str, jtype: str, parent: str, child: str, axis: str, xyz: str = "0 0 0") -> str:
        lim = '<limit lower="-1e3" upper="1e3" effort="0" velocity="0"/>' if jtype == "prismatic" else \
            '<limit lower="-3.141592653589793" upper="3.141592653589793" effort="0" velocity="0"/>'
        return (f'<joint name="{jname}" type="{jtype}"><parent link="{parent}"/><child link="{child}"/>'
                f'<origin xyz="{xyz}" rpy="0 0 0"/><axis xyz="{axis}"/>{lim}</joint>')

    ax = {k: f"0 {v:g} 0" for k, v in AXIS_SIGN.items()}
    parts = [f'<?xml version="1.0"?>\n<robot name="{name}">', '<link name="world"/>',
             '<link name="base_x_link"/>', '<link name="base_z_link"/>',
             f'<link name="hat">{inertial(params.hat)}</link>',
             joint("base_x", "prismatic", "world", "base_x_link", "1 0 0"),
             joint("base_z", "prismatic", "base_x_link", "base_z_link", "0 0 1"),
             joint("pitch", "revolute", "base_z_link", "hat", ax["pitch"])]
    for side in SIDES:
        if side not in legs:
            continue
        s = side[0]
        th, sh, ft = (params.segment(side, n) for n in ("thigh", "shank", "foot"))
        parts += [f'<link name="{s}_thigh">{inertial(th)}</link>',
                  f'<link name="{s}_shank">{inertial(sh)}</link>',
                  f'<link name="{s}_foot">{inertial(ft)}</link>',
                  joint(f"{s}_hip", "revolute", "hat", f"{s}_thigh", ax["hip"]),
                  joint(f"{s}_knee", "revolute", f"{s}_thigh", f"{s}_shank", ax["knee"], f"0 0 {f(-th.length)}"),
                  joint(f"{s}_ankle", "revolute", f"{s}_shank", f"{s}_foot", ax["ankle"], f"0 0 {f(-sh.length)}")]
    parts.append("</robot>\n")
    return "\n".join(parts)


#: World angle of each segment axis in the neutral pose, as atan2(z, x) of the axis vector, rad.
NEUTRAL_AXIS_ANGLE = {"hat": np.pi / 2, "thigh": -np.pi / 2, "shank": -np.pi / 2, "foot": 0.0}

Kinematics = tuple[np.ndarray, np.ndarray, np.ndarray]


def _axis_angle(u: Kinematics) -> Kinematics:
    """atan2 angle of a planar vector (x, z) and its first two time derivatives (analytic)."""
    p, v, a = (np.asarray(x, dtype=float) for x in u)
    r2 = p[:, 0] ** 2 + p[:, 1] ** 2
    cross_v = p[:, 0] * v[:, 1] - p[:, 1] * v[:, 0]
    ang = unwrap(np.arctan2(p[:, 1], p[:, 0]))
    angd = cross_v / r2
    dot_v = p[:, 0] * v[:, 0] + p[:, 1] * v[:, 1]
    angdd = (p[:, 0] * a[:, 1] - p[:, 1] * a[:, 0]) / r2 - 2 * cross_v * dot_v / r2 ** 2
    return ang, angd, angdd


def _length(u: Kinematics) -> Kinematics:
    """Length of a planar vector and its first two time derivatives (analytic)."""
    p, v, a = (np.asarray(x, dtype=float) for x in u)
    L = np.hypot(p[:, 0], p[:, 1])
    pv = p[:, 0] * v[:, 0] + p[:, 1] * v[:, 1]
    Ld = pv / L
    Ldd = ((v[:, 0] * v[:, 0] + v[:, 1] * v[:, 1]) + (p[:, 0] * a[:, 0] + p[:, 1] * a[:, 1])) / L - pv ** 2 / L ** 3
    return L, Ld, Ldd


def _diff(a: Kinematics, b: Kinematics) -> Kinematics:
    return tuple(np.asarray(x, dtype=float) - np.asarray(y, dtype=float) for x, y in zip(a, b, strict=True))


def chain_coordinates(model: SagittalModel, pelvis: Kinematics, hat_axis: Kinematics,
                      legs: Mapping[str, Mapping[str, Kinematics]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Model coordinates from measured joint centres and segment axes, with exact derivatives.

    Every argument is a triple ``(position, velocity, acceleration)`` of (n, 2) lab ``(x, z)``
    arrays (m, m/s, m/s²) — e.g. filtered markers and the filter's derivatives.

    Parameters
    ----------
    model
        The model (its ``legs`` and ``sliding`` decide what is used).
    pelvis
        Hip joint centre (both hips in the sagittal projection): the base position.
    hat_axis
        A vector along the trunk pointing up (e.g. shoulder - hip).
    legs
        Per side: ``"knee"`` and ``"ankle"`` joint centres, ``"foot_axis"``: a vector along the
        foot's long axis pointing forward (e.g. MT5 - heel), the X axis of the foot frame, and — for
        models with ``com_follows_length`` — ``"foot_com"``, the measured foot COM (e.g. the heel–MT5
        midpoint).

    Returns
    -------
    q, qd, qdd
        (n, nq) each.  Segment angles follow the thigh (hip→knee) and shank (knee→ankle) lines.
        With ``"knee"`` / ``"ankle"`` in ``model.sliding`` the joint centres are reproduced exactly
        (``tz`` = minus the change of segment length from the model's nominal length, ``tx`` = 0);
        without, the segment lengths are the model's constants and the distal joints of the model
        depart from the measured ones by the length changes.
    """
    if "hip" in model.sliding:
        raise InputError(None, "chain_coordinates places both hips at the pelvis point; expected a model without "
                         "sliding hips", field="sliding")
    n = np.asarray(pelvis[0]).shape[0]
    q, qd, qdd = np.zeros((n, model.nq)), np.zeros((n, model.nq)), np.zeros((n, model.nq))
    for k in range(2):
        q[:, k], qd[:, k], qdd[:, k] = (np.asarray(x, dtype=float)[:, k] for x in pelvis)

    def theta(axis: Kinematics, seg: str) -> Kinematics:  # world angle about +Y = -(atan2 - neutral)
        a, ad, add = _axis_angle(axis)
        return -(a - NEUTRAL_AXIS_ANGLE[seg]), -ad, -add

    th_h = theta(hat_axis, "hat")
    for k in range(3):
        (q, qd, qdd)[k][:, 2] = th_h[k]
    for side in model.legs:
        s = side[0]
        leg = legs[side]
        thigh_vec = _diff(leg["knee"], pelvis)
        shank_vec = _diff(leg["ankle"], leg["knee"])
        th_t = theta(thigh_vec, "thigh")
        th_s = theta(shank_vec, "shank")
        th_f = theta(leg["foot_axis"], "foot")
        for k, arr in enumerate((q, qd, qdd)):
            arr[:, model.index(f"{s}_hip")] = th_h[k] - th_t[k]
            arr[:, model.index(f"{s}_knee")] = th_s[k] - th_t[k]
            arr[:, model.index(f"{s}_ankle")] = th_s[k] - th_f[k]
        for joint, vec, parent in (("knee", thigh_vec, "thigh"), ("ankle", shank_vec, "shank")):
            com_slider = f"{s}_{parent}_com_tz" in model.coordinate_names
            if joint not in model.sliding and not com_slider:
                continue  # rigid segment: its measured length is not a coordinate
            L = _length(vec)
            L0 = model.params.segment(side, parent).length
            if joint in model.sliding:
                for k, arr in enumerate((q, qd, qdd)):
                    arr[:, model.index(f"{s}_{joint}_tz")] = -(L[k] - (L0 if k == 0 else 0.0))
            if com_slider:  # COM at its fraction of the measured length
                c = -model.params.segment(side, parent).com[1] / L0
                for k, arr in enumerate((q, qd, qdd)):
                    arr[:, model.index(f"{s}_{parent}_com_tz")] = -c * (L[k] - (L0 if k == 0 else 0.0))
        if f"{s}_foot_com_tx" in model.coordinate_names:
            if "foot_com" not in leg:
                raise KeyError(f"model {s}_foot_com sliders need legs[{side!r}]['foot_com'] (measured foot COM)")
            u = _in_frame(_diff(leg["foot_com"], leg["ankle"]), th_f)
            nominal = model.params.segment(side, "foot").com
            for k, arr in enumerate((q, qd, qdd)):
                off = u[k] - (nominal if k == 0 else 0.0)
                arr[:, model.index(f"{s}_foot_com_tx")] = off[:, 0]
                arr[:, model.index(f"{s}_foot_com_tz")] = off[:, 1]
    return q, qd, qdd


def _in_frame(w: Kinematics, theta: Kinematics) -> Kinematics:
    """A lab vector ``w`` (with derivatives) expressed in a frame rotating by ``theta`` about +Y, with derivatives.

    ``w = R(θ) u``; with ``J(x, z) = (z, -x)`` (``dR/dθ v = J(R v)``):
    ``u̇ = Rᵀ (ẇ - θ̇ J(w))`` and ``ü = Rᵀ (ẅ - θ̈ J(w) + θ̇² w - 2 θ̇ J(R u̇))``.
    """
    p, v, a = (np.asarray(x, dtype=float) for x in w)
    th, thd, thdd = (np.asarray(x, dtype=float) for x in theta)

    def J(x: np.ndarray) -> np.ndarray:
        return np.stack([x[:, 1], -x[:, 0]], axis=1)

    u = rotate(-th, p)
    ud = rotate(-th, v - thd[:, None] * J(p))
    udd = rotate(-th, a - thdd[:, None] * J(p) + (thd ** 2)[:, None] * p - 2 * thd[:, None] * J(rotate(th, ud)))
    return u, ud, udd
