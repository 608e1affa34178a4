"""Both ankle-foot angles of one recording on one time base (the input of echo control).

One reader for every source that carries both ankles (issue 15: it was coded twice, in the echo
stage and in the prosthesis gait input):

* a directory of Xsens MT Manager exports with a sensor map (shank + foot sensors per side;
  :func:`gaitlab.io.xsens.bilateral_ankle_angles`);
* an MVNX file (``jLeftAnkle`` / ``jRightAnkle`` joint angles);
* an OpenSim coordinates file (``.mot`` / ``.sto``, e.g. inverse kinematics) with
  ``ankle_angle_l`` and ``ankle_angle_r`` (degrees or radians as its ``inDegrees`` line says);
* any recording :func:`gaitlab.io.read.read_trial` reads that carries Plug-in Gait
  ``L/RAnkleAngles``, or else knee, ankle, heel and toe markers (sagittal projection).

All angles: ankle-foot angle, rad, dorsiflexion +.  OpenSim's ``ankle_angle`` has the same sign
(+ lifts the toes: checked by forward kinematics of subject01.osim in
``tests/test_opensim_reference.py`` and against gaitlab's marker angles in ``tests/test_echo_opensim.py``).
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gaitlab.datasets import sha256_file
from gaitlab.errors import InputError
from gaitlab.io import mvnx, xsens
from gaitlab.io.opensim import read_storage
from gaitlab.io.read import read_trial
from gaitlab.kinematics import kinematics_from_trial
from gaitlab.signal import fill_gaps, find_gaps

SIDES = ("left", "right")
PIG_ANKLE = {"left": ("LAnkleAngles", "LAnkleAnglesV"), "right": ("RAnkleAngles", "RAnkleAnglesV")}
#: OpenSim coordinate names of the ankles (gait2392 / Rajagopal / gait10dof18musc models).
OPENSIM_ANKLE = {"left": "ankle_angle_l", "right": "ankle_angle_r"}
OPENSIM_SUFFIXES = (".mot", ".sto")
#: Largest deviation of a time step from the median step (fraction) for a uniformly sampled .mot.
UNIFORM_STEP_TOLERANCE = 0.01


@dataclass
class Bilateral:
    """Both ankle-foot angles of one recording on one time base.

    Attributes
    ----------
    angle : side -> (n,) rad, dorsiflexion +.
    rate : Hz.
    source : the input path.
    sha256 : of the file (or of the sorted per-file hashes of a directory).
    kind : ``"xsens"``, ``"mvnx"``, ``"opensim"``, ``"pig"`` or ``"markers"``.
    notes : what was read (columns, conventions, gaps).
    time : (n,) s, the recording's own time of each sample (None: ``arange(n) / rate``).
    neutral : side -> rad, the neutral subtracted from the IMU angles (Xsens only, else None).
    """

    angle: dict[str, np.ndarray]
    rate: float
    source: Path
    sha256: str
    kind: str
    notes: list[str] = field(default_factory=list)
    time: np.ndarray | None = None
    neutral: dict[str, float] | None = None


def is_opensim_storage(p: Path) -> bool:
    """True for an OpenSim ``.mot`` / ``.sto`` file name.

    Parameters
    ----------
    p
        A path (only its suffix is looked at).
    """
    return p.suffix.lower() in OPENSIM_SUFFIXES


def load_bilateral(path: str | os.PathLike, sensor_map: str | os.PathLike | dict | None = None,
                   principal_axes: bool = False) -> Bilateral:
    """Read the left and right ankle-foot angles of a recording (see the module docstring).

    Parameters
    ----------
    path
        The recording: file or Xsens export folder.
    sensor_map
        Segment -> device map (file or dict), for a folder of Xsens exports.
    principal_axes
        For Xsens exports, functional flexion axes instead of the nearest sensor axes
        (:func:`gaitlab.io.xsens.ankle_foot_angle`).
    """
    p = Path(path)
    if not p.exists():
        raise InputError(p, "no such file or directory; expected a recording with both ankles")
    if p.is_dir() and not (p / "trial.json").is_file():
        return _load_xsens(p, sensor_map, principal_axes)
    if p.suffix.lower() == ".mvnx":
        return _load_mvnx(p)
    if is_opensim_storage(p):
        return load_opensim(p)
    return _load_trial(p)


def _load_xsens(p: Path, sensor_map: str | os.PathLike | dict | None, principal_axes: bool) -> Bilateral:
    if sensor_map is None:
        raise InputError(p, "a directory of Xsens exports needs a sensor map; expected --sensor-map FILE "
                         "with lines like 'shank_r = 00B4227D'", field="sensor-map")
    smap = sensor_map if isinstance(sensor_map, dict) else xsens.parse_sensor_map(sensor_map)
    time, angles, rate, info = xsens.bilateral_ankle_angles(p, smap, principal=principal_axes)
    files = {dev: f for f in p.glob("*.txt") for dev in smap.values() if f.name.upper().endswith(f"_{dev}.TXT")}
    h = hashlib.sha256()
    for seg in sorted(smap):  # devices of the map that are not needed for the ankles may be absent
        if smap[seg] in files:
            h.update(f"{seg}={sha256_file(files[smap[seg]])}\n".encode())

    def axes(a: dict) -> str:
        return f"mediolateral {a['ml']}, reference {a['ref']}, PCA angle {a['pca_angle_deg']:.1f} deg"

    notes = [f"{s}: neutral {np.degrees(info[s]['neutral']):.2f} deg from standing samples "
             f"{info[s]['standing']}, {info[s]['axes']} flexion axes, shank axes ({axes(info[s]['shank_axes'])}), "
             f"foot axes ({axes(info[s]['foot_axes'])})" for s in SIDES]
    return Bilateral(angles, rate, p, h.hexdigest(), "xsens", notes, np.asarray(time, dtype=float),
                     {s: float(info[s]["neutral"]) for s in SIDES})


def _load_mvnx(p: Path) -> Bilateral:
    rec = mvnx.read_mvnx_recording(p)
    angles = {}
    for side, joint in (("left", "jLeftAnkle"), ("right", "jRightAnkle")):
        if joint not in rec.joint_angles:
            raise InputError(p, f"no {joint} joint angles; found {sorted(rec.joint_angles)}", field="jointAngle")
        angles[side] = rec.flexion(joint)  # z of the ZXY decomposition: dorsiflexion +
    return Bilateral(angles, rec.frame_rate, p, sha256_file(p), "mvnx", ["MVNX jointAngle Z (dorsiflexion +)"])


def load_opensim(p: Path) -> Bilateral:
    """Both ankles from an OpenSim coordinates file (``ankle_angle_l`` / ``ankle_angle_r``).

    Parameters
    ----------
    p
        The ``.mot`` / ``.sto`` file.

    Notes
    -----

    The ``inDegrees`` header line decides the unit (``yes``: degrees, converted to rad; ``no``:
    rad); a file without it is refused, as is one without both ankle columns (the error names the
    columns found) or with non-uniform time steps.
    """
    cols = list(OPENSIM_ANKLE.values())
    df, header = read_storage(p, to_radians=False)
    missing = [c for c in cols if c not in df.columns]
    if missing:
        found = [c for c in df.columns if c != "time"]
        shown = ", ".join(found[:12]) + (f", ... ({len(found)} columns)" if len(found) > 12 else "")
        raise InputError(p, f"no {' / '.join(missing)} column; expected both {cols[0]} and {cols[1]} "
                         f"(found: {shown or 'none'})", field=missing[0])
    unit = str(header.get("inDegrees", "")).strip().lower()
    if unit not in ("yes", "no"):
        raise InputError(p, f"inDegrees {header.get('inDegrees')!r}; expected an 'inDegrees=yes' or "
                         "'inDegrees=no' header line saying the unit of the angles", field="inDegrees")
    t = df["time"].to_numpy(float)
    if t.size < 3:
        raise InputError(p, f"{t.size} rows; expected a recording of several strides", field="time")
    dt = np.diff(t)
    step = float(np.median(dt))
    worst = float(np.max(np.abs(dt - step)))
    if worst > UNIFORM_STEP_TOLERANCE * step:
        k = int(np.argmax(np.abs(dt - step)))
        raise InputError(p, f"time step {dt[k]:.6g} s at row {k + 2} differs from the median {step:.6g} s; "
                         "expected uniformly sampled rows", field="time")
    angles = {}
    for side, col in OPENSIM_ANKLE.items():
        a = df[col].to_numpy(float)
        angles[side] = np.radians(a) if unit == "yes" else a
    notes = [f"OpenSim coordinates {cols[0]} (left), {cols[1]} (right), "
             f"{'degrees' if unit == 'yes' else 'radians'} (inDegrees={unit}); dorsiflexion + as in gaitlab"]
    rate = (t.size - 1) / (t[-1] - t[0])  # the mean step: 6-digit time columns round single steps
    return Bilateral(angles, float(rate), p, sha256_file(p), "opensim", notes, t)


def _load_trial(p: Path) -> Bilateral:
    trial = read_trial(p)
    sha = trial.provenance.get("sha256") or (sha256_file(p) if p.is_file() else
                                             hashlib.sha256(str(p).encode()).hexdigest())
    angles = {}
    for side in SIDES:
        for name in PIG_ANKLE[side]:
            if name in trial.model_outputs:
                unit = trial.model_units.get(name, "")
                if unit != "rad":
                    raise InputError(p, f"{name} unit {unit!r}; expected rad", field=name)
                angles[side] = np.asarray(trial.model_outputs[name], dtype=float)[:, 0]
                break
    if len(angles) == 2:
        return Bilateral(angles, float(trial.point_rate), p, sha, "pig", ["Plug-in Gait AnkleAngles X"])
    rate = float(trial.point_rate)
    angles = {side: fill_gaps(a, max_gap=int(0.1 * rate) + 1)[0] for side, a in marker_ankle_angles(trial, p).items()}
    valid = np.isfinite(angles["left"]) & np.isfinite(angles["right"])
    runs = find_gaps(~valid)  # runs of frames where both ankles are known
    if not runs:
        raise InputError(p, "no frame with all knee/ankle/heel/toe markers on both sides; expected continuous "
                         "marker trajectories", field="markers")
    a, b = max(runs, key=lambda r: r[1] - r[0])
    notes = ["ankle angle from the markers by gaitlab.kinematics (dorsiflexion +)"]
    if (a, b) != (0, valid.size):
        notes.append(f"marker gaps: using frames {a}..{b - 1} of {valid.size} (longest span with both ankles; "
                     "gaps <= 0.1 s filled)")
    return Bilateral({s: v[a:b] for s, v in angles.items()}, rate, p, sha, "markers", notes)


def marker_ankle_angles(trial: Any, path: Path) -> dict[str, np.ndarray]:
    """Sagittal ankle angles (rad, dorsiflexion +) of both sides from the markers.

    Uses :func:`gaitlab.kinematics.kinematics_from_trial`, so every marker set gaitlab knows
    (Plug-in Gait, ISB, Winter, leg2d names) works; ``{"left": (n,), "right": (n,)}``, NaN
    where a marker is missing.

    Parameters
    ----------
    trial
        A :class:`gaitlab.trial.Trial` with markers.
    path
        Its file, for error messages.
    """
    try:
        kin = kinematics_from_trial(trial)
    except InputError as exc:
        raise InputError(path, f"no ankle angles: neither Plug-in Gait {PIG_ANKLE['left'][0]} / "
                         f"{PIG_ANKLE['right'][0]} nor a known marker set ({exc.message}); expected a "
                         "recording with both ankles", field="ankle angle") from None
    missing = [s for s in SIDES if s not in kin.legs]
    if missing:
        raise InputError(path, f"no {' / '.join(missing)} ankle markers; expected a recording with both ankles",
                         field="ankle angle")
    return {side: np.asarray(kin.joint_angles[f"{side[0]}_ankle"], dtype=float) for side in SIDES}
