"""The trial data model: one object per recording.

Conventions (applied by every reader, recorded in :attr:`Trial.lab_rotation`):

* Lab frame: right-handed, **X = direction of progression, Y = to the subject's left,
  Z = up**.  Readers rotate the file's lab frame into this one at read time
  (``x_gaitlab = R @ x_file``) and record ``R``.  ``R`` is a proper rotation except for
  files whose lab frame is mirrored (left-handed, e.g. some Cortex exports): then it is a
  reflection (det = -1) and the reader's provenance notes say so.
* Units: SI — positions m, forces N, moments N·m, angles rad, time s.
* Markers: ``(n_frames, 3)`` arrays in m, NaN where the marker is missing.
* Force plates: force **applied to the body** by the plate (N), centre of pressure (m,
  NaN where ``|Fz|`` is below the threshold), free moment about the vertical through the
  COP (N·m), all in the gaitlab lab frame at the analog rate.
* Events: time in s from the file's first frame.

Trials are immutable in spirit: methods return new objects, never modify in place.
Save / load is lossless to a directory: ``trial.json`` (metadata, events, units,
provenance) plus one ``.npz`` per table (markers, analogs, force plates, model outputs).
npz is chosen because it is columnar (one named array per column), exact for float64,
needs nothing beyond numpy, and is loaded with ``allow_pickle=False`` — no code ever runs
from a data file.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from gaitlab import __version__
from gaitlab.datasets import sha256_file
from gaitlab.errors import InputError
from gaitlab.io.atomic import atomic_open, read_json, write_json
from gaitlab.kinematics import progression_rotation as heading_rotation
from gaitlab.signal import find_gaps, resample

FORMAT_VERSION = 1
SIDES = ("left", "right")


@dataclass(frozen=True)
class Event:
    """A gait event.

    Attributes
    ----------
    label : e.g. ``"Foot Strike"``, ``"Foot Off"``.
    side : ``left``, ``right`` or ``general``.
    time : s from the first frame.
    source : where it came from (``file``, a plate, a marker method ...).
    """

    label: str
    side: str
    time: float
    source: str = "file"


@dataclass
class ForcePlate:
    """One force platform at the analog rate, in the gaitlab lab frame.

    Attributes
    ----------
    force : (n, 3) N, force applied to the body.
    cop : (n, 3) m, centre of pressure, NaN where |Fz| < threshold.
    free_moment : (n, 3) N·m, moment about the COP (only the vertical component is physical).
    corners : (4, 3) m, plate corners (NaN if unknown).
    rate : Hz.
    name : the plate's label in the file (may be empty).
    """

    force: np.ndarray
    cop: np.ndarray
    free_moment: np.ndarray
    corners: np.ndarray
    rate: float
    name: str = ""

    def resampled(self, rate: float, n: int) -> ForcePlate:
        """This plate resampled to ``n`` samples at ``rate`` (block average when downsampling).

        Parameters
        ----------
        rate
            Target rate, Hz.
        n
            Number of samples wanted.
        """
        if abs(rate - self.rate) < 1e-9 * rate and n == self.force.shape[0]:
            # same rate and length: an exact copy (interpolation would spread the COP mask)
            return replace(self, force=self.force.copy(), cop=self.cop.copy(),
                           free_moment=self.free_moment.copy(), rate=rate)
        t_old = np.arange(self.force.shape[0]) / self.rate
        t_new = np.arange(n) / rate
        if self.rate > rate and abs(self.rate / rate - round(self.rate / rate)) < 1e-9:
            k = int(round(self.rate / rate))
            m = min(n, self.force.shape[0] // k)

            def avg(a: np.ndarray) -> np.ndarray:
                """NaN-ignoring mean of each block of k samples (NaN where a block has none): equal to
                ``np.nanmean(blocks, axis=1)`` to the last bit, summing the k strided columns in turn
                (~2.5x faster than nanmean's reduction over the short middle axis)."""
                out = np.full((n, 3), np.nan)
                if not m:
                    return out
                blocks = a[: m * k].reshape(m, k, 3)
                nan = np.isnan(blocks)
                if not nan.any():  # force and free moment: no mask to count
                    tot = blocks[:, 0].copy()
                    for j in range(1, k):
                        tot += blocks[:, j]
                    out[:m] = tot / k
                    return out
                ok = ~nan
                vals = np.where(ok, blocks, 0.0)
                tot, cnt = vals[:, 0].copy(), ok[:, 0].astype(np.intp)
                for j in range(1, k):
                    tot += vals[:, j]
                    cnt += ok[:, j]
                with np.errstate(invalid="ignore", divide="ignore"):
                    out[:m] = tot / cnt
                return out

            return replace(self, force=avg(self.force), cop=avg(self.cop), free_moment=avg(self.free_moment),
                           rate=rate)
        return replace(self, force=resample(t_old, self.force, t_new),
                       cop=resample(t_old, self.cop, t_new),
                       free_moment=resample(t_old, self.free_moment, t_new), rate=rate)


#: Keys of :attr:`Subject.measurements` and their SI units (``{side}`` = ``left`` / ``right``).  Readers fill
#: what the file records (C3D: Plug-in Gait ``PROCESSING`` parameters, see :mod:`gaitlab.io.c3d`).
SUBJECT_MEASUREMENTS = {
    "leg_length_{side}": "m",           # ASIS to medial malleolus (Plug-in Gait LegLength)
    "asis_trochanter_{side}": "m",      # ASIS to greater trochanter, perpendicular (Davis 1991)
    "knee_width_{side}": "m",           # medio-lateral knee width (femoral epicondyles)
    "ankle_width_{side}": "m",          # medio-lateral ankle width (malleoli)
    "inter_asis": "m",                  # distance between the ASIS
    "marker_diameter": "m",
    "static_plantar_flexion_{side}": "rad",  # foot offset from a static trial (Plug-in Gait StaticPlantFlex)
    "thigh_rotation_{side}": "rad",     # thigh wand rotation offset (Plug-in Gait ThighRotation, static KAD)
    "shank_rotation_{side}": "rad",     # shank wand rotation offset (Plug-in Gait ShankRotation)
    "ankle_abadd_{side}": "rad",        # ankle centre ab / adduction offset (Plug-in Gait / CGM 2.x AnkleAbAdd)
}


@dataclass
class Subject:
    """Subject data.

    Attributes
    ----------
    mass : kg, or None when unknown.
    height : m, or None when unknown.
    prosthesis_side : ``"left"`` / ``"right"`` / None.
    name : subject label in the file (may be empty).
    measurements : anthropometric measurements recorded with the trial, SI units, keys of
        :data:`SUBJECT_MEASUREMENTS` (e.g. ``{"knee_width_left": 0.102, "leg_length_right": 0.92}``);
        absent keys were not recorded.
    """

    mass: float | None = None
    height: float | None = None
    prosthesis_side: str | None = None
    name: str = ""
    measurements: dict[str, float] = field(default_factory=dict)

    def measurement(self, key: str, side: str | None = None) -> float | None:
        """One measurement (SI) or None: ``measurement("knee_width", "left")``, ``measurement("inter_asis")``.

        Parameters
        ----------
        key
            Measurement name without the side (``knee_width``, ``inter_asis``).
        side
            ``left`` / ``right`` for per-side measurements, None otherwise.
        """
        return self.measurements.get(f"{key}_{side}" if side else key)


@dataclass
class Trial:
    """One recording.  See the module docstring for frames and units.

    Attributes
    ----------
    point_rate : marker frame rate, Hz.
    markers : label -> (n, 3) m, lab frame (NaN where missing).
    analog_rate : Hz, or None without analog data.
    analogs : label -> (n_analog,) samples in ``analog_units``.
    analog_units : label -> unit as recorded.
    force_plates : the plates at the analog rate (:class:`ForcePlate`).
    events : gait events (:class:`Event`), s from the first frame.
    subject : :class:`Subject`.
    model_outputs : model outputs stored in the file (e.g. Plug-in Gait ``LAnkleMoment``): (n, 3) arrays.
    model_units : unit of each model output, e.g. ``{"LAnkleMoment": "N.m/kg"}`` (after conversion).
    lab_rotation : (3, 3) rotation from the file's lab frame into gaitlab's (x_gaitlab = R @ x_file).
    provenance : source path, sha256, reader, gaitlab version, and reader notes.
    start_time : s, time of the first frame in the original capture; event times are relative to it.
    """

    point_rate: float
    markers: dict[str, np.ndarray] = field(default_factory=dict)
    analog_rate: float | None = None
    analogs: dict[str, np.ndarray] = field(default_factory=dict)
    analog_units: dict[str, str] = field(default_factory=dict)
    force_plates: list[ForcePlate] = field(default_factory=list)
    events: list[Event] = field(default_factory=list)
    subject: Subject = field(default_factory=Subject)
    #: Model outputs stored in the file (e.g. Plug-in Gait ``LAnkleMoment``): (n, 3) arrays.
    model_outputs: dict[str, np.ndarray] = field(default_factory=dict)
    #: Units of each model output, e.g. ``{"LAnkleMoment": "N.m/kg"}`` (after conversion).
    model_units: dict[str, str] = field(default_factory=dict)
    #: Rotation from the file's lab frame into gaitlab's (x_gaitlab = R @ x_file).
    lab_rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    #: Source path, sha256, reader, gaitlab version, and reader notes.
    provenance: dict[str, Any] = field(default_factory=dict)
    #: Time of the first frame in the original capture (s); event times are relative to it.
    start_time: float = 0.0

    # ------------------------------------------------------------------ derived
    @property
    def n_frames(self) -> int:
        if self.markers:
            return next(iter(self.markers.values())).shape[0]
        if self.model_outputs:
            return next(iter(self.model_outputs.values())).shape[0]
        if self.force_plates and self.analog_rate:
            return int(self.force_plates[0].force.shape[0] * self.point_rate / self.analog_rate)
        return 0

    @property
    def time(self) -> np.ndarray:
        """Time of each point frame (s from the first frame)."""
        return np.arange(self.n_frames) / self.point_rate

    def marker(self, *names: str) -> np.ndarray:
        """First marker present among ``names`` (case-insensitive), (n, 3) m."""
        lut = {k.lower(): k for k in self.markers}
        for n in names:
            if n.lower() in lut:
                return self.markers[lut[n.lower()]]
        raise InputError(self.provenance.get("source"), f"none of the markers {list(names)} present; "
                         f"available: {sorted(self.markers)[:40]}", field="markers")

    def has_marker(self, *names: str) -> bool:
        lut = {k.lower() for k in self.markers}
        return any(n.lower() in lut for n in names)

    def plates_at_point_rate(self) -> list[ForcePlate]:
        """Force plates resampled to the point rate (n_frames samples)."""
        return [fp.resampled(self.point_rate, self.n_frames) for fp in self.force_plates]

    def gaps(self) -> dict[str, dict[str, int]]:
        """Per marker: number of gaps and longest gap (frames)."""
        out = {}
        for name, xyz in self.markers.items():
            g = find_gaps(np.all(np.isfinite(xyz), axis=1))
            out[name] = {"count": len(g), "longest": max((b - a for a, b in g), default=0)}
        return out

    def events_for(self, side: str | None = None, label: str | None = None) -> list[Event]:
        """The events of one side and / or one label.

        Parameters
        ----------
        side
            ``left`` / ``right`` / ``general``; None: every side.
        label
            Event label (``Foot Strike``); None: every label.
        """
        return [e for e in self.events if (side is None or e.side == side)
                and (label is None or e.label == label)]

    def with_(self, **changes: Any) -> Trial:
        """A copy with some fields replaced (never modifies ``self``)."""
        return replace(self, **changes)

    # ------------------------------------------------------------------ summary
    def summary(self) -> dict[str, Any]:
        """The ``gaitlab info --json`` object."""
        return {
            "format": self.provenance.get("format", "unknown"),
            "source": self.provenance.get("source"),
            "point_rate": self.point_rate,
            "frames": self.n_frames,
            "duration_s": self.n_frames / self.point_rate if self.point_rate else 0.0,
            "markers": list(self.markers),
            "analog_rate": self.analog_rate,
            "analog_channels": len(self.analogs),
            "force_plates": len(self.force_plates),
            "events": [{"label": e.label, "side": e.side, "time": round(e.time, 6)} for e in self.events],
            "subject": {"mass": self.subject.mass, "height": self.subject.height},
            "model_outputs": list(self.model_outputs),
            "gaps": self.gaps(),
            "lab_rotation": np.asarray(self.lab_rotation).tolist(),
        }

    # ------------------------------------------------------------------ save / load
    def save(self, directory: str | Path) -> Path:
        """Write the trial losslessly to ``directory`` (atomic per file).

        Parameters
        ----------
        directory
            The trial folder (created): ``trial.json`` plus ``.npz`` tables.
        """
        d = Path(directory)
        d.mkdir(parents=True, exist_ok=True)

        def npz(name: str, arrays: dict[str, np.ndarray]) -> None:
            with atomic_open(d / name, "wb") as fh:
                tables: dict[str, Any] = {k: np.asarray(v) for k, v in arrays.items()}
                np.savez(fh, **tables)

        npz("markers.npz", self.markers)
        npz("analogs.npz", self.analogs)
        npz("model_outputs.npz", self.model_outputs)
        fp_arrays = {}
        for i, fp in enumerate(self.force_plates):
            for key in ("force", "cop", "free_moment", "corners"):
                fp_arrays[f"{i}/{key}"] = getattr(fp, key)
        npz("force_plates.npz", fp_arrays)
        meta = {
            "format_version": FORMAT_VERSION,
            "gaitlab_version": __version__,
            "point_rate": self.point_rate,
            "analog_rate": self.analog_rate,
            "analog_units": self.analog_units,
            "marker_order": list(self.markers),
            "analog_order": list(self.analogs),
            "model_order": list(self.model_outputs),
            "model_units": self.model_units,
            "force_plates": [{"rate": fp.rate, "name": fp.name} for fp in self.force_plates],
            "events": [e.__dict__ for e in self.events],
            "subject": {**self.subject.__dict__, "measurements": dict(self.subject.measurements)},
            "lab_rotation": np.asarray(self.lab_rotation).tolist(),
            "provenance": self.provenance,
            "start_time": self.start_time,
        }
        write_json(d / "trial.json", meta, digits=None)  # exact: rates, event times round-trip
        return d

    @classmethod
    def load(cls, directory: str | Path) -> Trial:
        """Read a trial directory written by :meth:`save`.

        Parameters
        ----------
        directory
            A folder holding ``trial.json``; anything else is an :class:`~gaitlab.errors.InputError`.
        """
        d = Path(directory)
        meta_path = d / "trial.json"
        if not meta_path.is_file():
            raise InputError(d, "not a gaitlab trial directory; expected trial.json")
        meta = read_json(meta_path)
        if meta.get("format_version") != FORMAT_VERSION:
            raise InputError(meta_path, f"format_version {meta.get('format_version')!r}; "
                             f"expected {FORMAT_VERSION}", field="format_version")

        def npz(name: str, order: list[str]) -> dict[str, np.ndarray]:
            p = d / name
            try:
                with np.load(p, allow_pickle=False) as z:
                    data = {k: z[k] for k in z.files}
            except FileNotFoundError:
                raise InputError(p, "missing table file") from None
            except (ValueError, OSError) as exc:
                raise InputError(p, f"unreadable npz ({exc})") from None
            return {k: data[k] for k in order} if order else data

        try:
            fp_data = npz("force_plates.npz", [])
            plates = []
            for i, fpm in enumerate(meta["force_plates"]):
                plates.append(ForcePlate(
                    force=fp_data[f"{i}/force"], cop=fp_data[f"{i}/cop"],
                    free_moment=fp_data[f"{i}/free_moment"], corners=fp_data[f"{i}/corners"],
                    rate=float(fpm["rate"]), name=fpm.get("name", "")))
            return cls(
                point_rate=float(meta["point_rate"]),
                markers=npz("markers.npz", meta["marker_order"]),
                analog_rate=meta["analog_rate"],
                analogs=npz("analogs.npz", meta["analog_order"]),
                analog_units=meta["analog_units"],
                force_plates=plates,
                events=[Event(**e) for e in meta["events"]],
                subject=Subject(**meta["subject"]),
                model_outputs=npz("model_outputs.npz", meta["model_order"]),
                model_units=meta["model_units"],
                lab_rotation=np.asarray(meta["lab_rotation"], dtype=float),
                provenance=meta["provenance"],
                start_time=float(meta.get("start_time", 0.0)),
            )
        except KeyError as exc:
            raise InputError(meta_path, f"missing entry {exc}", field=str(exc)) from None


_IDENTITY_BYTES = np.eye(3).tobytes()


def progression_rotation(pelvis_xyz: np.ndarray) -> np.ndarray:
    """Rotation about the vertical taking the walking direction to +X, snapped to the nearest lab axis.

    The readers' lab frame: labs walk along an axis, and a quarter-turn keeps coordinates exact.
    The heading itself (and when there is none) is :func:`gaitlab.kinematics.progression_rotation`'s
    exact heading; this function only snaps it to a multiple of 90 degrees.

    Parameters
    ----------
    pelvis_xyz
        (n, 3) pelvis (or any trunk marker) trajectory in a Z-up lab frame, m (NaN allowed).

    Returns
    -------
    (3, 3) rotation matrix ``R`` with ``x_new = R @ x``.  Identity when the pelvis moves < 5 cm
    horizontally (treadmill, standing) or has < 2 valid samples.
    """
    exact = heading_rotation(pelvis_xyz)  # [[cos a, sin a, 0], [-sin a, cos a, 0], [0, 0, 1]]
    if exact.tobytes() == _IDENTITY_BYTES:  # no heading (bitwise: a heading of exactly 0 has a -0.0 entry)
        return np.eye(3)
    ang = np.arctan2(exact[0, 1], exact[0, 0])  # the heading a, in (-pi, pi]
    ang = np.round(ang / (np.pi / 2)) * (np.pi / 2)
    c, s = np.cos(-ang), np.sin(-ang)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]).round(12)


def make_provenance(source: str | Path, reader: str, fmt: str, notes: list[str] | None = None) -> dict:
    """Provenance block for a trial read from ``source``.

    Parameters
    ----------
    source
        The file read (its sha256 is recorded when it is a file).
    reader
        The reading function, e.g. ``"gaitlab.io.c3d (ezc3d 1.5.9)"``.
    fmt
        Format name (a key of :data:`gaitlab.io.read.READERS`).
    notes
        Reader notes (one sentence each).
    """
    p = Path(source)
    return {
        "source": str(p),
        "sha256": sha256_file(p) if p.is_file() else None,
        "reader": reader,
        "format": fmt,
        "gaitlab_version": __version__,
        "notes": notes or [],
    }
