"""The UWA lower-body model's static calibration, stored in a C3D's ``PROCESSING`` group, as landmark trajectories.

Vicon Nexus trials processed with the UWA (University of Western Australia) lower-body model carry, as subject
parameters, the anatomical landmarks of the static trial expressed in the technical frame of each thigh / shank
triad (``LLFCpointerRelTechX/Y/Z``: lateral femoral condyle digitised with a pointer, in the left thigh triad
LTH1-3; ``LLMALAnatRelTech``: lateral malleolus, in the shank triad LTB1-3; ``LKHA1`` / ``LKHA2``: two points of
the mean helical knee axis, in the thigh triad).  The dynamic trial holds the triads only.  This module rebuilds
the landmarks in every frame (CAST, :mod:`gaitlab.calibration`) so the ``uwa-reltech`` marker set of
:mod:`gaitlab.markersets` reads them like markers.  The frame rule (:func:`gaitlab.calibration.uwa_triad_frame`)
is the model's (UWALBStatic.mod); on ``motonms__Fast_Walking.c3d`` it is also, of every three-marker frame rule,
the one under which the stored hip centre keeps the steadiest distance to the pelvis markers and the malleoli to
the foot markers (all four segments; measured 2026-12-17).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from gaitlab import calibration
from gaitlab.errors import InputError

#: Suffix of the rebuilt landmarks' labels (``LLFC_cast``): never a label a lab uses for a physical marker.
SUFFIX = "_cast"
#: landmark -> (PROCESSING parameter stems tried in order, triad prefix); ``{s}`` = L / R.
LANDMARKS: dict[str, tuple[tuple[str, ...], str]] = {
    "LFC": (("{s}LFCpointerRelTech", "{s}LFCAnatRelTech"), "TH"),
    "MFC": (("{s}MFCpointerRelTech", "{s}MFCAnatRelTech"), "TH"),
    "LMAL": (("{s}LMALAnatRelTech",), "TB"),
    "MMAL": (("{s}MMALAnatRelTech",), "TB"),
    "KHA1": (("{s}KHA1",), "TH"),
    "KHA2": (("{s}KHA2",), "TH"),
}


def _number(proc: Mapping[str, Any], key: str, path: Any) -> float:
    """PROCESSING ``key``'s value as a float: the first element of a non-empty numeric value, else InputError."""
    try:
        v = np.asarray(proc[key], dtype=float).ravel()
    except (TypeError, ValueError):
        v = np.array([np.nan])
        shown = repr(proc[key])[:40]
    else:
        shown = repr(v.tolist())[:40] if v.size else "empty"
    if v.size == 0 or not np.isfinite(v[0]):
        raise InputError(path, f"UWA static calibration value {shown}; expected a number", field=f"PROCESSING:{key}")
    return float(v[0])


def _vector(proc: Mapping[str, Any], stem: str, path: Any = None) -> np.ndarray | None:
    """PROCESSING ``stem`` + X / Y / Z as a (3,) vector in the file's point unit; None when the file has none of the
    three or all are 0 (not set).

    Raises
    ------
    InputError
        One or two of the three are missing, or a value is not a finite number (names ``PROCESSING:{stem}X``).
    """
    lut = {str(k).upper(): k for k in proc}
    keys = [lut.get(f"{stem}{axis}".upper()) for axis in "XYZ"]
    if all(k is None for k in keys):
        return None
    if any(k is None for k in keys):
        have = ", ".join(f"{stem}{ax}" for ax, k in zip("XYZ", keys, strict=True) if k is not None)
        raise InputError(path, f"UWA static calibration point {stem} has only {have}; expected X, Y and Z",
                         field=f"PROCESSING:{stem}")
    v = np.array([_number(proc, k, path) for k in keys if k is not None])
    return v if np.any(v != 0.0) else None


def _flag(proc: Mapping[str, Any], name: str, path: Any = None) -> float:
    """PROCESSING flag ``name`` (0.0 when the file has none; InputError when it is not a number)."""
    lut = {str(k).upper(): k for k in proc}
    key = lut.get(name.upper())
    return 0.0 if key is None else _number(proc, key, path)


def optimal_hip(proc: Mapping[str, Any], markers: Mapping[str, np.ndarray], side: str, to_m: float,
                path: Any = None) -> np.ndarray | None:
    """The UWA model's functional hip centre (``OptimalHip`` = 1: ``{s}OptimalHip`` in the pelvis frame), (n, 3) m.

    The model's pelvis (UWALBDynamic.mod): origin the mid-ASIS, ``[PELO, RASI - LASI, SACR - PELO, zyx]``
    (:func:`gaitlab.calibration.segment_frame`), SACR the mid-PSIS where both PSIS markers exist, else the SACR
    marker.  None when the file's ``OptimalHip`` is not 1 or the parameter / a pelvis marker is missing.

    Parameters
    ----------
    proc
        The C3D's ``PROCESSING`` parameters (name -> value).
    markers
        label -> (n, 3) m, the file's lab frame (LASI, RASI, LPSI + RPSI or SACR).
    side
        ``"L"`` or ``"R"``.
    to_m
        Metres per point unit (the parameter is in the file's point unit).
    path
        The file, named in an error (a malformed parameter: :func:`_vector`).
    """
    local = _vector(proc, f"{side}OptimalHip", path)
    lut = {k.upper(): k for k in markers}
    if _flag(proc, "OptimalHip", path) != 1.0 or local is None or not {"LASI", "RASI"} <= set(lut):
        return None
    la, ra = (np.asarray(markers[lut[k]], dtype=float) for k in ("LASI", "RASI"))
    if {"LPSI", "RPSI"} <= set(lut):
        sacr = 0.5 * (np.asarray(markers[lut["LPSI"]], dtype=float) + np.asarray(markers[lut["RPSI"]], dtype=float))
    elif "SACR" in lut:
        sacr = np.asarray(markers[lut["SACR"]], dtype=float)
    else:
        return None
    pelo = 0.5 * (la + ra)
    o, axes = calibration.segment_frame(pelo, ra - la, sacr - pelo, "zyx")
    return calibration.to_global(o, axes, local * to_m)


def uwa_landmarks(params: Mapping[str, Any], markers: Mapping[str, np.ndarray], to_m: float,
                  notes: list[str] | None = None, path: Any = None) -> dict[str, np.ndarray]:
    """The UWA calibration landmarks rebuilt in every frame, plus each side's knee centre.

    Parameters
    ----------
    params
        The C3D parameters (group -> name -> value); only ``PROCESSING`` is read.
    markers
        label -> (n, 3) m in the file's lab frame (the triads ``{s}TH1-3`` / ``{s}TB1-3``).
    to_m
        Metres per point unit (the parameters are in the file's point unit).
    notes
        Provenance notes, appended to (also: a side whose calibration is incomplete, and what it lacks).
    path
        The file, named in an error.

    Returns
    -------
    label -> (n, 3) m, the file's lab frame: ``{s}LFC_cast``, ``{s}MFC_cast``, ``{s}LMAL_cast``, ``{s}MMAL_cast``
    and ``{s}KJC_cast`` (the condyle midpoint, projected on the helical knee axis ``{s}KHA1`` - ``{s}KHA2`` when
    the file's ``HelicalKnee`` is 1 or 2, as the UWA model does), ``{s}HJC_cast`` (:func:`optimal_hip`) where the
    file has it; empty without UWA parameters.  NaN in frames
    where a triad marker is missing.

    Raises
    ------
    InputError
        A calibration value the file has is malformed (not a number, an incomplete X / Y / Z): names
        ``PROCESSING:<name>``.
    """
    proc = params.get("PROCESSING") or {}
    if not proc:
        return {}
    lut = {k.upper(): k for k in markers}
    out: dict[str, np.ndarray] = {}
    for s in ("L", "R"):
        pts: dict[str, np.ndarray] = {}
        lacking: list[str] = []
        for name, (stems, triad) in LANDMARKS.items():
            local = next((v for v in (_vector(proc, st.format(s=s), path) for st in stems) if v is not None), None)
            labels = [lut.get(f"{s}{triad}{i}") for i in (1, 2, 3)]
            if local is None:
                continue
            if any(lab is None for lab in labels):
                lacking.append(f"{name} (triad {s}{triad}1-3 incomplete in the trial)")
                continue
            o, axes = calibration.uwa_triad_frame(*(np.asarray(markers[lab], dtype=float) for lab in labels
                                                    if lab is not None))
            pts[name] = calibration.to_global(o, axes, local * to_m)
        need = ("LFC", "MFC", "LMAL", "MMAL")
        if not set(need) <= set(pts):
            if notes is not None and (pts or lacking):
                miss = [n for n in need if n not in pts and not any(x.startswith(n + " ") for x in lacking)]
                notes.append(f"{s} UWA static calibration incomplete, the leg's condyles / malleoli not rebuilt: "
                             + "; ".join(lacking + [f"{n} ({' / '.join(st.format(s=s) for st in LANDMARKS[n][0])} "
                                                    "X/Y/Z not in PROCESSING)" for n in miss]))
            continue
        kjc = 0.5 * (pts["LFC"] + pts["MFC"])
        helical = _flag(proc, "HelicalKnee", path) in (1.0, 2.0) and {"KHA1", "KHA2"} <= set(pts)
        if helical:
            kjc = calibration.project_on_line(kjc, pts["KHA1"], pts["KHA2"])
        for name in ("LFC", "MFC", "LMAL", "MMAL"):
            out[f"{s}{name}{SUFFIX}"] = pts[name]
        out[f"{s}KJC{SUFFIX}"] = kjc
        hjc = optimal_hip(proc, markers, s, to_m, path)
        if hjc is not None:
            out[f"{s}HJC{SUFFIX}"] = hjc
        if notes is not None:
            shift = np.nanmedian(np.linalg.norm(kjc - 0.5 * (pts["LFC"] + pts["MFC"]), axis=1)) * 1000.0
            notes.append(f"{s} condyles, malleoli and knee centre rebuilt from the UWA static calibration in "
                         f"PROCESSING ({s}LFC / {s}MFC in the {s}TH1-3 triad, {s}LMAL / {s}MMAL in {s}TB1-3; CAST)"
                         + (f"; knee centre on the helical knee axis {s}KHA1-{s}KHA2 ({shift:.1f} mm from the "
                            "condyle midpoint, median)" if helical else "; knee centre = condyle midpoint"))
    return out
