"""Marker sets beyond Plug-in Gait: tables by name, detection from a trial's labels, and marker maps.

:mod:`gaitlab.kinematics` knows Plug-in Gait, ISB, leg2d and Winter labels.  This module adds the other
sets the real-trial corpus holds (tables :data:`SETS`) and any other set through a *marker map* (a TOML
file naming which labels play which anatomical role, :func:`marker_map`; read by
:func:`gaitlab.io.marker_map.read_marker_map`).  A set is turned into the
Plug-in Gait labels the kinematics route reads (:func:`canonical_markers`): each role's point is one
marker or the mean of several (knee = midpoint of the lateral and medial epicondyle markers where both
exist), so the route, its hip regression and its checks are the same for every set.

Roles (:data:`ROLES`), per side unless noted: ``asis``; ``psis`` or the single ``sacrum``; ``knee`` and
``ankle`` (lateral + medial markers, or lateral only: in the sagittal plane the lateral marker projects
near the joint centre); ``heel``; ``toe`` (second metatarsal head, or the mean of the first and fifth);
optional ``trunk`` (single).  The hip centre comes from a named regression (:data:`HIP_REGRESSIONS`), or from
the set's optional per-side ``hip`` role where the file holds the lab's own hip centre (the UWA model's
functional one).
"""

from __future__ import annotations

import contextlib
import contextvars
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from gaitlab.calibration import MIN_CLUSTER_MARKERS, calibrate_landmark, reconstruct_landmark, reference_configuration
from gaitlab.errors import InputError

SIDES = ("left", "right")
#: Roles of a marker set; ``sacrum`` and ``trunk`` are single markers, the others one per side.
ROLES = ("asis", "psis", "sacrum", "knee", "ankle", "heel", "toe", "trunk", "hip")
SINGLE_ROLES = ("sacrum", "trunk")
#: Roles every leg needs (besides the pelvis: both ASIS and both PSIS or the sacrum).
LEG_ROLES = ("knee", "ankle", "heel", "toe")
#: Hip-centre regressions the kinematics route implements (gaitlab.kinematics.hjc_harrington / hjc_davis):
#: Harrington et al. 2007, J. Biomech. 40:595-602 (pelvic width and depth); Davis et al. 1991, Hum. Mov. Sci.
#: 10:575-587 (leg length).
HIP_REGRESSIONS = ("harrington", "davis")
#: Plug-in Gait labels each role is written to for the kinematics route (``{s}`` = L / R); a second knee /
#: ankle marker (the medial one) goes to ``*_2``, which the route averages with the first.
CANONICAL = {"asis": "{s}ASI", "psis": "{s}PSI", "sacrum": "SACR", "knee": "{s}KNE", "ankle": "{s}ANK",
             "heel": "{s}HEE", "toe": "{s}TOE", "trunk": "C7", "hip": "{s}HJC_set"}

#: A role's alternatives: each a tuple of labels whose mean is the role's point; the first alternative
#: whose labels are all present wins.  ``{s}`` is the side prefix of the set.
Alternatives = tuple[tuple[str, ...], ...]


@dataclass(frozen=True)
class MarkerSet:
    """A marker set: role -> alternatives (:data:`Alternatives`), side prefixes, hip regression, source."""

    name: str
    description: str
    roles: Mapping[str, Alternatives]
    prefixes: Mapping[str, str] = field(default_factory=lambda: {"left": "L", "right": "R"})
    hip_regression: str = "harrington"
    #: Davis et al. 1991 only: leg length per side (m), ASIS to medial malleolus.
    leg_length: Mapping[str, float] | None = None
    #: role -> what a trial of this set must add for the role when it is missing (said in the error), e.g. the
    #: static calibration a cluster-only set needs.
    needs: Mapping[str, str] = field(default_factory=dict)
    #: Static calibration (CAST, :mod:`gaitlab.calibration`): landmark label -> (its cluster's labels, the
    #: cluster's reference configuration (k, 3) m, the landmark in it (3,) m), from a marker map's ``[static]``
    #: trial; a walking trial without the landmark has it rebuilt from the cluster.
    calibration: Mapping[str, tuple[tuple[str, ...], np.ndarray, np.ndarray]] = field(default_factory=dict)

    def labels(self, role: str, side: str) -> Alternatives:
        """The role's alternatives with the side prefix filled in."""
        pre = self.prefixes.get(side, "")
        return tuple(tuple(lab.format(s=pre) for lab in alt) for alt in self.roles.get(role, ()))


#: What a cluster-only set needs for a knee / ankle centre (CAST: Cappozzo et al. 1995).
_STATIC_NEEDS = ("the {landmarks} markers of a static calibration trial, to carry on the {segments} cluster "
                 "(CAST); the walking trial has none (give the static trial in a marker map's [static] table)")

#: What a set with thigh / shank clusters but no knee / ankle landmarks in the walk needs (the static
#: trial's epicondyles and malleoli, carried on the clusters: CAST).
_CLUSTER_ONLY_NEEDS = {
    "knee": _STATIC_NEEDS.format(joint="knee", landmarks="femoral epicondyle", segments="thigh"),
    "ankle": _STATIC_NEEDS.format(joint="ankle", landmarks="malleolus", segments="shank"),
}

#: The sets of the real-trial corpus beyond those :mod:`gaitlab.kinematics` knows (survey of the labels
#: of all 51 trials: ``python -m gaitlab.corpus FILES``, :func:`gaitlab.corpus.survey`).
SETS: dict[str, MarkerSet] = {s.name: s for s in (
    MarkerSet("uwa-reltech", "UWA lower-body model (Besier et al. 2003, J. Biomech. 36:1159-1168): thigh / shank "
              "triads TH1-3 / TB1-3 carrying the static trial's femoral condyles and malleoli (PROCESSING "
              "*RelTech, rebuilt by CAST: gaitlab.io.reltech -> {s}LFC_cast ...; knee centre on the helical knee "
              "axis; hip centre the model's functional one, OptimalHip in the pelvis), ASI, PSI / SACR, CAL, "
              "MT1 + MT5",
              {"asis": (("{s}ASI",),), "psis": (("{s}PSI",),), "sacrum": (("SACR",),),
               "knee": (("{s}KJC_cast",), ("{s}LFC_cast", "{s}MFC_cast")),
               "ankle": (("{s}LMAL_cast", "{s}MMAL_cast"),), "heel": (("{s}CAL",),),
               "toe": (("{s}MT1", "{s}MT5"),), "trunk": (("C7",),), "hip": (("{s}HJC_cast",),)}),
    MarkerSet("ior", "IORgait / CAST anatomical landmarks (Cappozzo et al. 1995, Clin. Biomech. 10:171-178; "
              "Leardini et al. 2007, Gait Posture 26:560-571): ASIS, PSIS, lateral / medial epicondyles (LE, "
              "ME), malleoli (LM, MM), calcaneus (CA), first / fifth metatarsal heads (IMH, VMH)",
              {"asis": (("{s}ASIS",),), "psis": (("{s}PSIS",),), "knee": (("{s}LE", "{s}ME"), ("{s}LE",)),
               "ankle": (("{s}LM", "{s}MM"), ("{s}LM",)), "heel": (("{s}CA",),),
               "toe": (("{s}SMH",), ("{s}IMH", "{s}VMH"), ("{s}VMH",), ("{s}IIT",)), "trunk": (("C7",),)}),
    MarkerSet("cluster-medial", "thigh / shank clusters with lateral and medial femoral condyle and malleolus "
              "markers (OpenSim example gait trials, Vicon Nexus 1.8): LFC / MFC, LMAL / MMAL, CAL, MT2",
              {"asis": (("{s}ASI",),), "psis": (("{s}PSI",),), "knee": (("{s}LFC", "{s}MFC"), ("{s}LFC",)),
               "ankle": (("{s}LMAL", "{s}MMAL"), ("{s}LMAL",)), "heel": (("{s}CAL",),),
               "toe": (("{s}MT2",), ("{s}MT1", "{s}MT5")), "trunk": (("C7",),)}),
    MarkerSet("codamotion", "Codamotion gait wands (Charnwood Dynamics): L.ASIS, L.PSIS, L.Knee, L.Ankle, L.Heel, "
              "L.Toe with femoral / tibial wands",
              {"asis": (("{s}ASIS",),), "psis": (("{s}PSIS",),), "knee": (("{s}Knee",),), "ankle": (("{s}Ankle",),),
               "heel": (("{s}Heel",),), "toe": (("{s}Toe",),)},
              prefixes={"left": "L.", "right": "R."}),
    MarkerSet("nih-kgc", "NIH knee grand challenge set (Fregly et al. 2012, J. Orthop. Res. 30:503-513; Vicon "
              "Nexus, AnyBody AMMR): LAsis / LPsis, thigh and shank clusters (LThighSuperior / Inferior / Lateral, "
              "LShankSuperior / Inferior / Lateral), LPatella, LHeel, LToe and midfoot markers; the epicondyle / "
              "malleolus markers LKneeLateral / LKneeMedial / LAnkleLateral / LAnkleMedial only in the static trial "
              "(AnyBody/knee-grand-challenge-4th MarkerProtocol.GC6.any)",
              {"asis": (("{s}Asis",),), "psis": (("{s}Psis",),), "sacrum": (("Sacral",),),
               "knee": (("{s}KneeLateral", "{s}KneeMedial"), ("{s}KneeLateral",)),
               "ankle": (("{s}AnkleLateral", "{s}AnkleMedial"), ("{s}AnkleLateral",)),
               "heel": (("{s}Heel",),), "toe": (("{s}Toe",),)},
              needs=_CLUSTER_ONLY_NEEDS),
    MarkerSet("cluster-hybrid", "Qualisys 'hybrid' set (c3d.org sample 26): L_ASIS, SACRUM, thigh / shank clusters "
              "L_THIGH_1-4 / L_SHANK_1-4, L_HEEL, L_MT_1, L_MT_5; the knee and ankle landmarks only in the static "
              "trial",
              {"asis": (("{s}ASIS",),), "sacrum": (("SACRUM",),), "heel": (("{s}HEEL",),),
               "toe": (("{s}MT_1", "{s}MT_5"),)},
              prefixes={"left": "L_", "right": "R_"},
              needs=_CLUSTER_ONLY_NEEDS),
    MarkerSet("bts", "BTS SMART lower-case labels (Davis et al. 1991 protocol): r asis, sacrum, r bar 1 / r bar 2 "
              "(thigh / shank wands), r knee 1 (lateral epicondyle), RATT (tibial tuberosity), SCR1 / SCR2 (shank), "
              "r mall / r ankle (lateral malleolus), r heel, r met (fifth metatarsal head)",
              {"asis": (("{s} asis",),), "sacrum": (("sacrum",),), "knee": (("{s} knee 1",),),
               "ankle": (("{s} mall",), ("{s} ankle",)), "heel": (("{s} heel",),), "toe": (("{s} met",),),
               "trunk": (("c7",),)},
              prefixes={"left": "l", "right": "r"},
              needs={"ankle": "a lateral malleolus marker; no published rule places the ankle centre from the knee, "
                              "tibial tuberosity, shank and foot markers alone"}),
    MarkerSet("helen-hayes-lower", "Helen Hayes-style lower-case labels with a knee joint-line marker (c3d.org "
              "sample 26): l_asis, sacrum, l_knjntln, l_ankle, l_heel, l_toe",
              {"asis": (("{s}asis",),), "sacrum": (("sacrum",),), "knee": (("{s}knjntln",),),
               "ankle": (("{s}ankle",),), "heel": (("{s}heel",),), "toe": (("{s}toe",),)},
              prefixes={"left": "l_", "right": "r_"}),
)}

_ACTIVE: contextvars.ContextVar[MarkerSet | None] = contextvars.ContextVar("gaitlab_marker_map", default=None)


@dataclass(frozen=True)
class Detection:
    """A set found in a trial: its name, legs complete, and the labels each role uses per side."""

    set: MarkerSet
    legs: tuple[str, ...]
    used: Mapping[str, tuple[str, ...]]  # "left knee" -> ("LLE", "LME")
    #: Roles that do not use their first alternative: which they use and why (:func:`canonical_markers`).
    choices: tuple[str, ...] = ()

    @property
    def name(self) -> str:
        return self.set.name

    def note(self) -> str:
        """One line for results.json: the set, the legs and which labels play each role."""
        roles = "; ".join(f"{k} = {' + '.join(v) if len(v) > 1 else v[0]}" for k, v in self.used.items())
        return f"marker set '{self.name}' detected ({self.set.description}); legs {', '.join(self.legs)}: {roles}"


def _lookup(names: Sequence[str] | Mapping[str, Any]) -> dict[str, str]:
    return {str(n).strip().upper(): str(n) for n in names}


def _find(lut: Mapping[str, str], alts: Alternatives) -> tuple[str, ...] | None:
    for alt in alts:
        if alt and all(lab.upper() in lut for lab in alt):
            return tuple(lut[lab.upper()] for lab in alt)
    return None


def _roles_found(ms: MarkerSet, lut: Mapping[str, str]) -> tuple[dict[str, tuple[str, ...]], list[str], list[str]]:
    """(labels per role found, legs complete, roles missing) of one set on a trial's labels."""
    used: dict[str, tuple[str, ...]] = {}
    missing: list[str] = []
    for side in SIDES:
        hit = _find(lut, ms.labels("asis", side))
        if hit:
            used[f"{side} asis"] = hit
        else:
            missing.append(f"{side} asis")
    psis = {side: _find(lut, ms.labels("psis", side)) for side in SIDES}
    if psis["left"] and psis["right"]:
        used["left psis"], used["right psis"] = psis["left"], psis["right"]
    else:
        sac = _find(lut, ms.labels("sacrum", "left"))
        if sac:
            used["sacrum"] = sac
        else:
            missing.append("psis (both) or sacrum")
    pelvis_ok = not missing
    legs = []
    for side in SIDES:
        side_missing = []
        for role in LEG_ROLES:
            hit = _find(lut, ms.labels(role, side))
            if hit:
                used[f"{side} {role}"] = hit
            else:
                side_missing.append(f"{side} {role}")
        if pelvis_ok and not side_missing:
            legs.append(side)
        missing += side_missing
    trunk = _find(lut, ms.labels("trunk", "left"))
    if trunk:
        used["trunk"] = trunk
    for side in legs:  # optional: the set's own hip centre (the lab's calibration), used instead of a regression
        hip = _find(lut, ms.labels("hip", side))
        if hip:
            used[f"{side} hip"] = hip
    return used, legs, missing


def _wanted(ms: MarkerSet, role_side: str) -> str:
    """The labels a missing role would accept, e.g. 'LLE + LME or LLE'."""
    if role_side.startswith("psis"):
        alts = ms.labels("psis", "left") + ms.labels("psis", "right") + ms.labels("sacrum", "left")
    else:
        side, role = role_side.split(" ", 1)
        alts = ms.labels(role, side)
        if role in ms.needs:
            return (" or ".join(" + ".join(a) for a in alts) + ": " if alts else "") + ms.needs[role]
    return " or ".join(" + ".join(a) for a in alts) or "(no label in this set)"


def detect(names: Sequence[str] | Mapping[str, Any], sets: Sequence[MarkerSet] | None = None,
           path: Any = None) -> Detection:
    """The first set of ``sets`` (default: the active marker map, else :data:`SETS`) complete for a leg.

    Raises
    ------
    InputError
        No set is complete for either leg: names the closest set, the roles it still misses (with the
        labels it would accept) and the labels the file has.
    """
    if sets is None:
        active = _ACTIVE.get()
        sets = [active] if active is not None else list(SETS.values())
    lut0 = _lookup(names)
    best: tuple[int, MarkerSet, list[str]] | None = None
    for ms in sets:
        lut = {**lut0, **{k.upper(): k for k in calibrated(ms, lut0) if k.upper() not in lut0}}
        used, legs, missing = _roles_found(ms, lut)
        if legs:  # the leg roles of an incomplete leg are left out
            keep = {k: v for k, v in used.items()
                    if not (k.split(" ")[0] in SIDES and k.split(" ")[1] in LEG_ROLES and k.split(" ")[0] not in legs)}
            return Detection(ms, tuple(legs), keep)
        if best is None or len(used) > best[0]:
            best = (len(used), ms, missing)
    assert best is not None  # sets is never empty
    _, ms, missing = best
    why: dict[str, list[str]] = {}  # roles with the same want share one phrase
    for m in missing:
        why.setdefault(_wanted(ms, m), []).append(m)
    wanted = "; ".join(f"{', '.join(roles)} ({w})" for w, roles in why.items())
    labels = sorted(str(n) for n in names)
    raise InputError(path, f"no known marker set is complete for either leg (Plug-in Gait, ISB, leg2d, Winter, "
                     f"{', '.join(SETS)}); closest '{ms.name}' still needs {wanted}; the file's labels "
                     f"({len(labels)}): {', '.join(labels[:80])}{' ...' if len(labels) > 80 else ''}; name the "
                     "roles with --marker-map FILE (thigh / shank clusters alone need a static calibration)",
                     field="markers")


def known(name: str) -> bool:
    """Whether ``name`` is a set of this module or the active marker map."""
    active = _ACTIVE.get()
    return name in SETS or (active is not None and active.name == name)


def get(name: str) -> MarkerSet:
    active = _ACTIVE.get()
    if active is not None and active.name == name:
        return active
    try:
        return SETS[name]
    except KeyError:
        raise InputError(None, f"marker set {name!r}; expected one of {sorted(SETS)} or a marker map",
                         field="marker_set") from None


def calibrated(ms: MarkerSet, lut: Mapping[str, str]) -> list[str]:
    """The landmarks of ``ms``'s static calibration a trial can rebuild: those whose cluster has at least
    three markers among the trial's labels.

    Parameters
    ----------
    ms
        The set (its :attr:`MarkerSet.calibration`).
    lut
        The trial's labels, upper case -> as spelled.
    """
    return [lab for lab, (cluster, _, _) in ms.calibration.items()
            if sum(c.upper() in lut for c in cluster) >= MIN_CLUSTER_MARKERS]


def rebuild_landmarks(markers: Mapping[str, np.ndarray], ms: MarkerSet) -> dict[str, np.ndarray]:
    """The trial's markers plus the static-calibration landmarks of ``ms`` it lacks, rebuilt from their clusters
    (CAST: :func:`gaitlab.calibration.reconstruct_landmark`).

    Parameters
    ----------
    markers
        label -> (n, 3) m, lab frame.
    ms
        The set (its :attr:`MarkerSet.calibration`).

    Returns
    -------
    label -> (n, 3) m: a rebuilt landmark is NaN in frames where its cluster has fewer than three markers; a
    landmark the trial has is kept as measured.
    """
    out = dict(markers)
    lut = _lookup(markers)
    for lab in calibrated(ms, lut):
        if lab.upper() in lut:
            continue
        cluster, ref, local = ms.calibration[lab]
        n = next(iter(markers.values())).shape[0]
        pts = np.stack([np.asarray(markers[lut[c.upper()]], dtype=float) if c.upper() in lut
                        else np.full((n, 3), np.nan) for c in cluster], axis=1)
        out[lab] = reconstruct_landmark(pts, ref, local)
    return out


def canonical_markers(markers: Mapping[str, np.ndarray], name: str, path: Any = None
                      ) -> tuple[dict[str, np.ndarray], Detection]:
    """The trial's markers as the Plug-in Gait labels the kinematics route reads (:data:`CANONICAL`).

    Parameters
    ----------
    markers
        label -> (n, 3) positions, m, lab frame.
    name
        A set of :data:`SETS` or the active marker map.

    Returns
    -------
    (label -> (n, 3) m, the detection): each role's point is its marker, or the mean of its markers
    (a knee / ankle with lateral and medial markers gives ``{s}KNE`` / ``{s}KNE_2``, which the route
    averages); gaps (NaN) propagate.
    """
    markers = rebuild_landmarks(markers, get(name))
    det = _best_seen(detect(list(markers), [get(name)], path), markers)
    out: dict[str, np.ndarray] = {}
    for key, labels in det.used.items():
        parts = key.split(" ")
        side, role = (parts[0], parts[1]) if parts[0] in SIDES else ("left", parts[0])
        target = CANONICAL[role].format(s=side[0].upper())
        pts = [np.asarray(markers[lab], dtype=float) for lab in labels]
        if role in ("knee", "ankle") and len(pts) == 2:
            out[target], out[f"{target}_2"] = pts
        else:
            out[target] = pts[0] if len(pts) == 1 else np.mean(pts, axis=0)
    return out, det


def _seen(markers: Mapping[str, np.ndarray], labels: Sequence[str]) -> np.ndarray:
    """(n,) bool: the frames on which every marker of ``labels`` is seen (finite)."""
    return np.all([np.isfinite(np.asarray(markers[lab], dtype=float)).all(axis=1) for lab in labels], axis=0)


def _longest_run(ok: np.ndarray) -> tuple[int, int]:
    """``[start, stop)`` of the longest run of True in ``ok`` (the earlier on a tie; (0, 0) without one)."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], ok.astype(np.int8), [0]])))
    runs = list(zip(edges[::2], edges[1::2], strict=True))
    if not runs:
        return 0, 0
    a, b = max(runs, key=lambda r: r[1] - r[0])
    return int(a), int(b)


def _best_seen(det: Detection, markers: Mapping[str, np.ndarray]) -> Detection:
    """The detection with each role's alternative chosen as the richest (the earliest of the set's table, e.g.
    lateral + medial before lateral alone) whose markers are seen on every frame of the *usable window*: the
    longest run of frames on which every role the route needs (pelvis, legs, the set's hip) is seen through at
    least one of its alternatives.  Without one that covers the window, the alternative seen on most of its
    frames (the earlier on a tie).  One alternative for the whole trial: a joint centre never jumps between
    constructions.  A role that does not get its first alternative says which and why in
    :attr:`Detection.choices` (the kinematics route writes it into results.json).

    The route counts after its <= 0.1 s gap fill, so a short medial-marker gap keeps the midpoint; a gap outside
    the window (where another role is unseen anyway) does too.  motonms Walking1: right IMH + VMH seen together
    on 41 of 288 frames, the forefoot marker RIIT on the whole window: RIIT, the right plate stance in it.
    """
    lut = _lookup(markers)
    options: dict[str, list[tuple[str, ...]]] = {}
    for key, labels in det.used.items():
        parts = key.split(" ")
        alts = [labels]
        if parts[0] in SIDES:
            alts = [tuple(lut[lab.upper()] for lab in alt) for alt in det.set.labels(parts[1], parts[0])
                    if alt and all(lab.upper() in lut for lab in alt)] or [labels]
        options[key] = alts
    if all(len(alts) == 1 for alts in options.values()):
        return det
    seen = {key: [_seen(markers, alt) for alt in alts] for key, alts in options.items()}
    needed = [np.any(masks, axis=0) for key, masks in seen.items() if key != "trunk"]
    a, b = _longest_run(np.all(needed, axis=0))
    used = dict(det.used)
    choices: list[str] = []
    for key, alts in options.items():
        if len(alts) == 1:
            continue
        cover = [int(np.count_nonzero(m[a:b])) for m in seen[key]]
        full = [i for i, c in enumerate(cover) if c == b - a]
        pick = full[0] if full else int(np.argmax(cover))
        used[key] = alts[pick]
        if pick:
            first = alts[0]
            unseen = [lab for lab in first if not np.isfinite(np.asarray(markers[lab], float)[a:b]).all()]
            choices.append(f"{key} = {' + '.join(alts[pick])}, not {' + '.join(first)}: {', '.join(unseen)} "
                           f"unseen on {b - a - cover[0]} of the frames {a}-{b} where every role is seen "
                           f"(after the gap fill); {' + '.join(alts[pick])} "
                           f"{'is seen on all of them' if full else f'on {cover[pick]}'}")
    return replace(det, used=used, choices=tuple(choices))


@contextlib.contextmanager
def using(marker_map: MarkerSet | None) -> Iterator[None]:
    """Within this context, detection uses ``marker_map`` (and only it) instead of the built-in sets."""
    token = _ACTIVE.set(marker_map)
    try:
        yield
    finally:
        _ACTIVE.reset(token)


def active_map() -> MarkerSet | None:
    """The marker map in effect (:func:`using`), or ``None``."""
    return _ACTIVE.get()


@contextlib.contextmanager
def applied(marker_map: MarkerSet | None) -> Iterator[None]:
    """Within this context detection uses ``marker_map``; ``None`` leaves the map in effect (if any) as it is.

    Parameters
    ----------
    marker_map : MarkerSet or None
        The set to detect by (:func:`load`).
    """
    if marker_map is None:
        yield
        return
    with using(marker_map):
        yield


def record(marker_map: MarkerSet | None = None, source: str | Path | MarkerSet | None = None) -> dict[str, str] | None:
    """What a stage's results.json says of the marker map it used: ``name``, ``description`` and the ``file``
    it came from; the map in effect (:func:`using`) when ``marker_map`` is ``None``; ``None`` without one.

    Parameters
    ----------
    marker_map : MarkerSet or None
        The map the stage was given (:func:`load`).
    source : str, Path, MarkerSet or None
        The stage's ``marker_map`` argument (a path is recorded as ``file``).
    """
    ms = marker_map or active_map()
    if ms is None:
        return None
    out = {"name": ms.name, "description": ms.description}
    if isinstance(source, str | Path):
        out["file"] = str(source)
    return out


#: Keys a marker map's ``[roles]`` table accepts: the roles, with knee / ankle given as lateral + medial.
MAP_ROLE_KEYS = ("asis", "psis", "sacrum", "knee_lateral", "knee_medial", "ankle_lateral", "ankle_medial",
                 "heel", "toe", "trunk")


def marker_map(data: Mapping[str, Any], path: Any = None,
               static_markers: Mapping[str, np.ndarray] | None = None) -> MarkerSet:
    """A :class:`MarkerSet` from a marker map's parsed TOML (see :func:`gaitlab.io.marker_map.read_marker_map`,
    which reads the file and its ``[static]`` trial).

    Parameters
    ----------
    data
        The parsed TOML.
    path
        The marker map, named in errors.
    static_markers
        The ``[static]`` trial's markers, label -> (n, 3) m (required when ``data`` has a ``[static]`` table).
    """
    def bad(msg: str, fld: str) -> InputError:
        return InputError(path, msg, field=fld)

    name = data.get("name", "marker-map")
    if not isinstance(name, str) or not name.strip():
        raise bad(f"{name!r}; expected a non-empty string", "name")
    roles_in = data.get("roles")
    if not isinstance(roles_in, Mapping):
        raise bad("missing; expected a [roles] table (role = \"LABEL\", {s} for the side prefix)", "roles")
    unknown = sorted(set(roles_in) - set(MAP_ROLE_KEYS))
    if unknown:
        raise bad(f"{unknown} not understood; expected some of {list(MAP_ROLE_KEYS)}", "roles")

    def labels(key: str) -> tuple[str, ...]:
        v = roles_in.get(key)
        if v is None:
            return ()
        vals = [v] if isinstance(v, str) else v
        if not isinstance(vals, list) or not vals or not all(isinstance(x, str) and x.strip() for x in vals):
            raise bad(f"{v!r}; expected a label or a list of labels (averaged)", f"roles.{key}")
        return tuple(x.strip() for x in vals)

    roles: dict[str, Alternatives] = {}
    for role in ("asis", "psis", "sacrum", "heel", "toe", "trunk"):
        if labels(role):
            roles[role] = (labels(role),)
    for joint in ("knee", "ankle"):
        lat, med = labels(f"{joint}_lateral"), labels(f"{joint}_medial")
        if len(lat) > 1 or len(med) > 1:
            raise bad("one label each for the lateral and the medial marker", f"roles.{joint}")
        alts = [lat + med] if lat and med else []
        alts += [x for x in (lat, med) if x]
        if not alts:
            raise bad(f"the {joint} needs {joint}_lateral and / or {joint}_medial", f"roles.{joint}_lateral")
        roles[joint] = tuple(alts)
    for role in ("asis", "heel", "toe"):
        if role not in roles:
            raise bad(f"missing; expected the label of the {role} marker", f"roles.{role}")
    if "psis" not in roles and "sacrum" not in roles:
        raise bad("missing; expected psis (per side) or sacrum", "roles.psis")
    sides = data.get("sides", {"left": "L", "right": "R"})
    if not (isinstance(sides, Mapping) and set(sides) == set(SIDES) and all(isinstance(v, str) for v in
                                                                             sides.values())):
        raise bad(f"{sides!r}; expected {{left = \"L\", right = \"R\"}} (the prefix {{s}} stands for)", "sides")
    hip = data.get("hip", {})
    if not isinstance(hip, Mapping):
        raise bad(f"{hip!r}; expected a [hip] table", "hip")
    reg = hip.get("regression", "harrington")
    if reg not in HIP_REGRESSIONS:
        raise bad(f"{reg!r}; expected one of {list(HIP_REGRESSIONS)}", "hip.regression")
    leg_length = None
    if reg == "davis":
        ll = hip.get("leg_length")
        try:
            leg_length = {s: float(ll[s]) for s in SIDES}  # type: ignore[index]
        except (TypeError, KeyError, ValueError):
            raise bad(f"{ll!r}; Davis et al. 1991 needs leg_length = {{left = m, right = m}}",
                      "hip.leg_length") from None
        if not all(0.3 <= v <= 1.5 for v in leg_length.values()):
            raise bad(f"{leg_length}; expected 0.3-1.5 m (ASIS to medial malleolus)", "hip.leg_length")
    desc = str(data.get("description", f"marker map {path}" if path else "marker map"))
    ms = MarkerSet(name.strip(), desc, roles, dict(sides), reg, leg_length)
    if "static" not in data:
        return ms
    quality: list[str] = []
    if static_markers is None:
        raise InputError(path, "a [static] table needs its static trial's markers (read the map with "
                         "gaitlab.io.marker_map.read_marker_map)", field="static.file")
    cal = static_calibration(data["static"], ms, static_markers, path, quality)
    src = data["static"].get("file")
    return replace(ms, calibration=cal, description=f"{desc}; knee / ankle landmarks of the static trial {src} "
                   f"carried on the thigh / shank clusters (CAST; rms about the mean / frames: {', '.join(quality)})")


#: Largest rms scatter (m) of a static-trial landmark about its mean position in its cluster's reference
#: configuration that :func:`static_calibration` accepts.  In a static trial the landmark and its cluster are still
#: and rigid, so the scatter is marker noise (well under 1 mm with optoelectronic systems); above 2 mm the landmark
#: slid against the cluster (a loose marker, a mislabel, a pointer moved) — gaitlab's bar (review 2 #11).
MAX_STATIC_LANDMARK_RMS_M = 2e-3


#: Marker-map ``[static]`` keys: the static trial and, per segment, the cluster that carries its landmarks.
STATIC_KEYS = ("file", "thigh", "shank")


def check_static_table(table: Any, path: Any = None) -> None:
    """A marker map's ``[static]`` table has a ``file`` string and only :data:`STATIC_KEYS` (else InputError).

    Parameters
    ----------
    table
        The parsed ``[static]`` table.
    path
        The marker map, named in errors.
    """
    if not isinstance(table, Mapping) or not isinstance(table.get("file"), str):
        raise InputError(path, "missing; expected [static] file = \"STATIC.c3d\" with thigh = [...] and shank = "
                         "[...]", field="static.file")
    unknown = sorted(set(table) - set(STATIC_KEYS))
    if unknown:
        raise InputError(path, f"{unknown} not understood; expected some of {list(STATIC_KEYS)}",
                         field=f"static.{unknown[0]}")


def static_calibration(table: Any, ms: MarkerSet, static_markers: Mapping[str, np.ndarray], path: Any = None,
                       quality: list[str] | None = None) -> dict[str, tuple[tuple[str, ...], np.ndarray, np.ndarray]]:
    """A marker map's ``[static]`` table calibrated: each knee / ankle landmark of the static trial in the
    reference configuration of the thigh / shank cluster (CAST, Cappozzo et al. 1995).

    Parameters
    ----------
    table
        ``{"file": static trial (relative to the map's folder), "thigh": [cluster labels], "shank": [...]}``
        (``{s}`` for the side prefix).
    ms
        The map's set (roles, side prefixes).
    static_markers
        The static trial's markers, label -> (n, 3) m, lab frame (:func:`gaitlab.io.marker_map.read_marker_map`
        reads them).
    path
        The marker map (for errors).
    quality
        Appended to, per landmark: ``"LLE 0.4 mm / 120"`` (rms scatter about the mean, calibration frames).

    Raises
    ------
    InputError
        A bad table, an unreadable static trial, a landmark or cluster marker missing from it, no frame of
        it showing a landmark with three of its cluster's markers, or a landmark scattering more than
        :data:`MAX_STATIC_LANDMARK_RMS_M` about its mean in the cluster (it moved against the cluster).
    """
    def bad(msg: str, fld: str) -> InputError:
        return InputError(path, msg, field=f"static.{fld}")

    check_static_table(table, path)
    f = Path(table["file"])
    lut = _lookup(static_markers)
    out: dict[str, tuple[tuple[str, ...], np.ndarray, np.ndarray]] = {}
    for segment, joint in (("thigh", "knee"), ("shank", "ankle")):
        cl = table.get(segment)
        if cl is None:
            continue
        if not isinstance(cl, list) or len(cl) < 3 or not all(isinstance(c, str) for c in cl):
            raise bad(f"{cl!r}; expected a list of at least three cluster labels", segment)
        for side in SIDES:
            landmarks = {lab for alt in ms.labels(joint, side) for lab in alt}
            cluster = tuple(c.format(s=ms.prefixes[side]) for c in cl)
            lost = [c for c in cluster if c.upper() not in lut]
            if lost:
                raise bad(f"cluster markers {lost} not in the static trial {f.name}", segment)
            pts = np.stack([np.asarray(static_markers[lut[c.upper()]], dtype=float) for c in cluster], axis=1)
            try:
                ref = reference_configuration(pts)
            except ValueError:
                raise bad(f"no frame of {f.name} shows all of {list(cluster)}", segment) from None
            for lab in sorted(landmarks):
                if lab.upper() not in lut:
                    continue
                try:
                    landmark = np.asarray(static_markers[lut[lab.upper()]], dtype=float)
                    ref, local, rms, frames = calibrate_landmark(pts, landmark, ref)
                except ValueError:
                    raise bad(f"no frame of {f.name} shows {lab} with three of {list(cluster)}", segment) from None
                if not rms <= MAX_STATIC_LANDMARK_RMS_M:
                    raise bad(f"{lab} moves against the cluster {list(cluster)} in the static trial {f.name} (rms "
                              f"{rms * 1e3:.1f} mm about its mean over {frames} frames); expected <= "
                              f"{MAX_STATIC_LANDMARK_RMS_M * 1e3:g} mm (a loose or mislabelled marker?)", segment)
                out[lab] = (cluster, ref, local)
                if quality is not None:
                    quality.append(f"{lab} {rms * 1e3:.1f} mm / {frames}")
    if not out:
        raise bad(f"the static trial {f.name} has none of the knee / ankle landmarks the map names", "file")
    return out
