"""OpenSim text formats: TRC markers, Storage (.mot / .sto) tables, ExternalLoads XML, GRF trials.

Frames: OpenSim files are Y up, X forward, Z to the right.  Readers rotate into gaitlab's frame
(X forward, Y left, Z up) with :data:`R_OPENSIM` (``x_gaitlab = R @ x_file``) and record it in
``Trial.lab_rotation``; writers apply the inverse.  Units: TRC coordinates in the header's
``Units`` (mm / cm / m) -> m; GRF storages are N, m, N·m.

Storage tables are returned as ``(DataFrame, header)``: the frame has a ``time`` column (s) and
one column per file column, values exactly as written (degrees stay degrees unless the caller
asks for radians); ``header`` holds the key=value lines in file order plus ``name`` (the first
free line, e.g. ``Coordinates``) and ``comments`` (other free lines).  :func:`write_storage`
writes floats with ``repr`` (shortest round-trip form) so write -> read is float-exact.

XML is parsed through :func:`gaitlab.io.xml.parse_xml` (defusedxml: no DTD, no entity expansion, no
external entities; a size limit; every parser error an InputError).
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy.interpolate import CubicSpline

from gaitlab.errors import InputError
from gaitlab.events import CONTACT_THRESHOLD_N
from gaitlab.io.atomic import atomic_open
from gaitlab.io.tables import (
    R_YUP_XFWD,
    check_rate,
    parse_number,
    parse_numeric,
    rate_from_time,
    read_text,
    require_finite_columns,
    split_row,
)
from gaitlab.io.xml import parse_xml
from gaitlab.trial import ForcePlate, Trial, make_provenance

#: Rotation from OpenSim's frame (X forward, Y up, Z right) into gaitlab's (X forward, Y left, Z up).
R_OPENSIM = R_YUP_XFWD
#: Largest NumMarkers / NumFrames a TRC header may declare (the real files: 41 markers, 1,000 frames).
TRC_MAX_MARKERS = 10_000
TRC_MAX_FRAMES = 10_000_000
#: Length units accepted in a TRC header -> metres per unit.
TRC_UNITS = {"mm": 1e-3, "cm": 1e-2, "m": 1.0, "dm": 0.1, "in": 0.0254}
#: Largest XML file accepted (bytes); the ExternalLoads files used here are < 3 kB.
MAX_XML_BYTES = 16 * 1024 * 1024
#: Multi-component Storage data types (OpenSim 4 ``DataType=``) -> component suffixes.
STORAGE_COMPONENTS = {"Quaternion": ("w", "x", "y", "z"), "Vec3": ("x", "y", "z"),
                      "Vec6": ("0", "1", "2", "3", "4", "5"), "SpatialVec": ("rx", "ry", "rz", "tx", "ty", "tz")}
#: Column-name fragments that mark a load (not a coordinate) column: never converted deg -> rad.
_LOAD_WORDS = ("force", "torque", "moment")


# ============================================================================ handedness
def _side_pairs(names: Sequence[str]) -> list[tuple[str, str]]:
    """(right, left) marker-name pairs such as ``R.ASIS``/``L.ASIS``, ``RASI``/``LASI``, ``R_TOE``/``L_TOE``."""
    pairs = []
    lut = set(names)
    for n in names:
        m = re.match(r"^(R)([._]?)(.+)$", n) or re.match(r"^(r)([._])(.+)$", n)
        if m:
            other = ("L" if m.group(1) == "R" else "l") + m.group(2) + m.group(3)
            if other in lut:
                pairs.append((n, other))
    return pairs


def mirror_if_sides_swapped(markers: Mapping[str, np.ndarray]) -> bool:
    """True when right-side markers lie on the +Y (left) side of the gaitlab frame.

    Parameters
    ----------
    markers
        Name -> (n, 3) m, already in gaitlab's frame (Y = left).

    Returns
    -------
    bool
        True if the mean lateral offset (right minus left) over all R/L marker pairs is positive,
        i.e. the file's frame is left-handed (or mirrored) and Y must be negated.
    """
    diffs = []
    for r, left in _side_pairs(list(markers)):
        d = markers[r][:, 1] - markers[left][:, 1]
        d = d[np.isfinite(d)]
        if d.size:
            diffs.append(float(np.mean(d)))
    return bool(diffs) and float(np.mean(diffs)) > 0 and sum(d > 0 for d in diffs) > len(diffs) / 2


MIRROR_Y = np.diag([1.0, -1.0, 1.0])


# ============================================================================ TRC
def read_trc(path: str | Path, fix_handedness: bool = True) -> Trial:
    """Read an OpenSim / Motion Analysis ``.trc`` marker file.

    Layout: ``PathFileType 4 (X/Y/Z) name``; a line of keys (``DataRate CameraRate NumFrames
    NumMarkers Units ...``) and one of values; ``Frame# Time name1 <tab><tab> name2 ...``; axis
    labels ``X1 Y1 Z1 ...``; then (after an optional blank line) one row per frame.  Empty cells
    are missing markers (NaN).

    Parameters
    ----------
    path
        The TRC file.
    fix_handedness
        If right-side markers (``R.x`` / ``Rx`` / ``R_x`` with a matching left name) end up on the
        left of the gaitlab frame, the file's frame is mirrored: negate Y, record the reflection in
        ``lab_rotation`` (determinant -1) and add a note.

    Returns
    -------
    Trial
        ``markers`` (n, 3) m in gaitlab's frame (file Y-up rotated with :data:`R_OPENSIM`);
        ``point_rate`` from ``DataRate``; ``start_time`` the first time stamp.  Markers missing in
        every frame are dropped with a note.
    """
    p = Path(path)
    text = read_text(p)
    lines = text.splitlines()
    if len(lines) < 6:
        raise InputError(p, f"{len(lines)} lines; expected a 5-line TRC header and data", field="header")
    if not lines[0].startswith("PathFileType"):
        raise InputError(p, f"first line {lines[0][:40]!r}; expected 'PathFileType 4 (X/Y/Z) ...'", field="header")
    keys = split_row(lines[1], "\t")
    vals = split_row(lines[2], "\t")
    if len(vals) < len(keys):
        vals += [""] * (len(keys) - len(vals))
    meta = dict(zip(keys, vals, strict=False))
    for k in ("DataRate", "NumFrames", "NumMarkers", "Units"):
        if k not in meta:
            raise InputError(p, f"header keys {keys}; expected DataRate, NumFrames, NumMarkers, Units", field=k)
    rate = check_rate(p, parse_number(p, meta["DataRate"], "DataRate"), field="DataRate")
    n_frames = int(parse_number(p, meta["NumFrames"], "NumFrames", integer=True, lo=1, hi=TRC_MAX_FRAMES))
    n_markers = int(parse_number(p, meta["NumMarkers"], "NumMarkers", integer=True, lo=1, hi=TRC_MAX_MARKERS))
    units = meta["Units"].strip()
    if units not in TRC_UNITS:
        raise InputError(p, f"Units {units!r}; expected one of {sorted(TRC_UNITS)}", field="Units")
    name_cells = split_row(lines[3], "\t")
    if len(name_cells) < 2 or name_cells[0] != "Frame#" or name_cells[1].lower() != "time":
        raise InputError(p, f"line 4 starts {name_cells[:2]}; expected 'Frame#', 'Time'", field="header")
    names = [c for c in name_cells[2:] if c]
    if len(names) != n_markers:
        raise InputError(p, f"{len(names)} marker names but NumMarkers = {n_markers}", field="NumMarkers")
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise InputError(p, f"duplicate marker names {dup}; expected unique names", field="header")
    cols = ["Frame#", "Time"] + [f"{m}.{a}" for m in names for a in "XYZ"]
    rows = [(i + 1, split_row(ln, "\t")) for i, ln in enumerate(lines[5:], start=5) if ln.strip()]
    if len(rows) != n_frames:
        raise InputError(p, f"{len(rows)} data rows but NumFrames = {n_frames}", field="NumFrames")
    data = parse_numeric(p, rows, cols, empty_is_nan=True)
    t = data[:, 1]
    if np.isnan(t).any():
        raise InputError(p, "missing time stamps; expected a time in every row", field="Time")
    if len(t) > 1:
        file_rate = rate_from_time(p, t, field="Time", rel_tol=0.1)
        if abs(file_rate - rate) > 0.01 * rate:
            raise InputError(p, f"time column implies {file_rate:.4g} Hz but DataRate = {rate}", field="DataRate")
    scale = TRC_UNITS[units]
    notes = [f"units {units} -> m", "file frame (Y up, X forward, Z right) rotated to gaitlab"]
    markers: dict[str, np.ndarray] = {}
    for i, m in enumerate(names):
        xyz = data[:, 2 + 3 * i: 5 + 3 * i]
        if np.isnan(xyz).all():
            notes.append(f"marker {m} missing in every frame: dropped")
            continue
        markers[m] = xyz @ R_OPENSIM.T * scale
    if not markers:
        raise InputError(p, "every marker is missing in every frame; expected marker data", field="data")
    rot = R_OPENSIM.copy()
    if fix_handedness and mirror_if_sides_swapped(markers):
        markers = {k: v @ MIRROR_Y.T for k, v in markers.items()}
        rot = MIRROR_Y @ rot
        notes.append("right-side markers lay on the subject's left in the file frame (left-handed / mirrored lab "
                     "frame): Y negated so R* markers are on the right; lab_rotation is a reflection (det -1)")
    return Trial(point_rate=rate, markers=markers, lab_rotation=rot, start_time=float(t[0]),
                 provenance=make_provenance(p, "gaitlab.io.opensim.read_trc", "trc", notes))


def _fmt(v: float) -> str:
    """Shortest decimal that round-trips to the same float; NaN as ``NaN``."""
    if math.isnan(v):
        return "NaN"
    return repr(float(v))


def write_trc(trial: Trial, path: str | Path, units: str = "mm") -> Path:
    """Write the trial's markers as an OpenSim TRC (Y up, X forward, Z right), atomically.

    Parameters
    ----------
    trial
        Markers (n, 3) m in gaitlab's frame; written as ``R_OPENSIM.T @ x`` scaled to ``units``.
        The file is always in OpenSim's right-handed frame, whatever frame the trial was read from,
        so read -> write -> read reproduces the markers (a mirrored Cortex file comes back
        right-handed, with ``lab_rotation`` = :data:`R_OPENSIM`).
    units
        ``mm`` (default), ``cm`` or ``m``.  Values are written with ``repr`` precision; NaN -> empty.
    """
    p = Path(path)
    if units not in TRC_UNITS:
        raise InputError(p, f"units {units!r}; expected one of {sorted(TRC_UNITS)}", field="units")
    if not trial.markers:
        raise InputError(p, "trial has no markers to write", field="markers")
    names = list(trial.markers)
    bad = [n for n in names if not n or any(c in n for c in "\t\r\n")]
    if bad:
        raise InputError(p, f"marker names {bad} contain tabs/newlines or are empty", field="markers")
    inv = R_OPENSIM.T  # gaitlab -> OpenSim frame (exact: a signed permutation)
    n = trial.n_frames
    scale = 1.0 / TRC_UNITS[units]
    arr = np.hstack([trial.markers[m] @ inv.T * scale for m in names])
    t = trial.start_time + np.arange(n) / trial.point_rate
    out = [
        f"PathFileType\t4\t(X/Y/Z)\t{p.name}",
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames",
        f"{_fmt(trial.point_rate)}\t{_fmt(trial.point_rate)}\t{n}\t{len(names)}\t{units}\t"
        f"{_fmt(trial.point_rate)}\t1\t{n}",
        "Frame#\tTime\t" + "\t".join(f"{m}\t\t" for m in names).rstrip("\t"),
        "\t\t" + "\t".join(f"X{k}\tY{k}\tZ{k}" for k in range(1, len(names) + 1)),
        "",
    ]
    for i in range(n):
        cells = [str(i + 1), _fmt(t[i])] + ["" if math.isnan(v) else repr(float(v)) for v in arr[i]]
        out.append("\t".join(cells))
    with atomic_open(p, "w", encoding="utf-8", newline="\n") as fh:
        fh.write("\n".join(out) + "\n")
    return p


# ============================================================================ Storage
def read_storage(path: str | Path, to_radians: bool = False,
                 angle_columns: Sequence[str] | None = None) -> tuple[pd.DataFrame, dict[str, Any]]:
    """Read an OpenSim Storage file (``.mot`` / ``.sto``), version 1 or OpenSim-4 (version 2/3) style.

    Header: optional free first line (the table name), ``key=value`` lines (``version``, ``nRows``,
    ``nColumns``, ``inDegrees``, ``DataRate``, ``DataType``, ``OpenSimVersion`` ...), optional free
    comment lines, ``endheader``; then a tab/space separated column-label line starting with
    ``time`` and the rows.  ``nRows`` / ``nColumns`` are checked when present.  For
    ``DataType=Quaternion`` / ``Vec3`` ... (comma-joined cells) each column is split into
    ``<label>_<component>`` (e.g. ``torso_imu_w`` ... ``_z``).

    Parameters
    ----------
    to_radians
        When True and the header says ``inDegrees=yes``, convert the angle columns from degrees to
        radians (the header returned then says ``inDegrees=no``).  Default False: values unchanged.
    angle_columns
        Which columns are angles.  Default: every column except ``time`` and OpenSim translational
        coordinates (names ending ``_tx``, ``_ty``, ``_tz``); a file whose labels contain
        force/torque/moment is refused unless ``angle_columns`` is given (a GRF ``.mot`` often says
        ``inDegrees=yes`` although it holds no angle).

    Returns
    -------
    (DataFrame, dict)
        Columns ``time`` (s) and the file's labels, float64.  Header dict (see module docstring).
    """
    p = Path(path)
    text = read_text(p)
    lines = text.splitlines()
    header: dict[str, Any] = {}
    comments: list[str] = []
    end = None
    for i, ln in enumerate(lines):
        s = ln.strip()
        if s.lower() == "endheader":
            end = i
            break
        if not s:
            comments.append("")
            continue
        if "=" in s:
            k, v = s.split("=", 1)
            k, v = k.strip(), v.strip()
            if k:
                header[k] = v
                continue
        if i == 0:
            header["name"] = s
        else:
            comments.append(s)
        if i > 1000:
            break
    if end is None:
        raise InputError(p, "no 'endheader' line in the first 1000 lines; expected an OpenSim Storage header",
                         field="header")
    while comments and comments[-1] == "":
        comments.pop()
    header["comments"] = comments
    body = [(i + 1, ln) for i, ln in enumerate(lines[end + 1:], start=end + 1) if ln.strip()]
    if not body:
        raise InputError(p, "no column labels after endheader", field="header")
    sep = "\t" if "\t" in body[0][1] else None
    labels = split_row(body[0][1], sep)
    while labels and labels[-1] == "":
        labels.pop()
    if not labels or labels[0].lower() != "time":
        raise InputError(p, f"first column {labels[:1]}; expected 'time'", field="time")
    labels[0] = "time"
    if len(set(labels)) != len(labels):
        dup = sorted({c for c in labels if labels.count(c) > 1})
        raise InputError(p, f"duplicate column labels {dup}", field="header")
    dtype = header.get("DataType", "double")
    rows = [(i, split_row(ln, sep)) for i, ln in body[1:]]
    if dtype in STORAGE_COMPONENTS:
        comps = STORAGE_COMPONENTS[dtype]
        labels_out = ["time"] + [f"{c}_{s}" for c in labels[1:] for s in comps]
        rows = [(i, _split_components(p, i, cells, labels, comps)) for i, cells in rows]
    elif dtype != "double":
        raise InputError(p, f"DataType {dtype!r}; expected double, {', '.join(STORAGE_COMPONENTS)}",
                         field="DataType")
    else:
        labels_out = labels
    data = parse_numeric(p, rows, labels_out, min_rows=1)
    _check_count(p, header, "nRows", len(rows))
    _check_count(p, header, "nColumns", len(labels))
    if np.isnan(data[:, 0]).any():
        raise InputError(p, "missing time values", field="time")
    if len(data) > 1 and np.any(np.diff(data[:, 0]) <= 0):
        row = int(np.flatnonzero(np.diff(data[:, 0]) <= 0)[0])
        raise InputError(p, f"time not increasing at row {row + 2}", field="time")
    require_finite_columns(p, data, labels_out)
    df = pd.DataFrame(data, columns=labels_out)
    if to_radians and header.get("inDegrees", "no").strip().lower() == "yes":
        if angle_columns is None:
            loads = [c for c in labels_out[1:] if any(w in c.lower() for w in _LOAD_WORDS)]
            if loads:
                raise InputError(p, f"inDegrees=yes but columns {loads[:3]} are loads, not angles; pass "
                                 "angle_columns to say which columns to convert", field="inDegrees")
            angle_columns = [c for c in labels_out[1:] if not re.search(r"_t[xyz]$", c)]
        missing = [c for c in angle_columns if c not in df.columns]
        if missing:
            raise InputError(p, f"angle_columns {missing} not in the file", field="angle_columns")
        for c in angle_columns:
            df[c] = np.deg2rad(df[c].to_numpy())
        header["inDegrees"] = "no"
    return df, header


def _split_components(p: Path, lineno: int, cells: list[str], labels: list[str], comps: Sequence[str]) -> list[str]:
    out = [cells[0]] if cells else []
    for j, c in enumerate(cells[1:], start=1):
        parts = [x.strip() for x in c.split(",")]
        if len(parts) != len(comps):
            name = labels[j] if j < len(labels) else f"column {j + 1}"
            raise InputError(p, f"line {lineno}: cell {c[:40]!r} has {len(parts)} components; expected "
                             f"{len(comps)}", field=name)
        out += parts
    return out


def _check_count(p: Path, header: dict, key: str, actual: int) -> None:
    if key in header:
        declared = int(parse_number(p, header[key], key, integer=True, lo=0))
        if declared != actual:
            raise InputError(p, f"header says {declared}, file has {actual}", field=key)


def write_storage(df: pd.DataFrame, path: str | Path, header: Mapping[str, Any] | None = None) -> Path:
    """Write a Storage file (version-1 style) atomically; :func:`read_storage` returns it float-exactly.

    Parameters
    ----------
    df
        Must have a ``time`` column first, strictly increasing; other columns numeric.
    header
        As returned by :func:`read_storage`: ``name`` (first line, default the file stem), key=value
        entries (``nRows`` / ``nColumns`` are recomputed; ``version`` defaults to 1), ``comments``.
        ``DataType`` Quaternion / Vec3 ... re-joins ``<label>_<component>`` columns with commas.
    """
    p = Path(path)
    header = dict(header or {})
    cols = list(df.columns)
    if not cols or cols[0] != "time":
        raise InputError(p, f"first column {cols[:1]}; expected 'time'", field="time")
    for c in cols:
        if not isinstance(c, str) or not c or any(ch in c for ch in "\t\r\n ="):
            raise InputError(p, f"column label {c!r} is empty or holds tab/space/newline/'='", field="columns")
    arr = df.to_numpy(dtype=float)
    if len(arr) > 1 and np.any(np.diff(arr[:, 0]) <= 0):
        raise InputError(p, "time is not strictly increasing", field="time")
    dtype = header.get("DataType", "double")
    if dtype in STORAGE_COMPONENTS:
        comps = STORAGE_COMPONENTS[dtype]
        k = len(comps)
        if (len(cols) - 1) % k:
            raise InputError(p, f"{len(cols) - 1} data columns are not groups of {k} ({dtype})", field="DataType")
        labels = ["time"]
        for g in range(1, len(cols), k):
            base = cols[g].rsplit("_", 1)[0]
            if [f"{base}_{s}" for s in comps] != cols[g:g + k]:
                raise InputError(p, f"columns {cols[g:g + k]}; expected {base}_{comps}", field="DataType")
            labels.append(base)
    else:
        labels = cols
    comments = list(header.pop("comments", []))
    version = str(header.get("version", "1"))
    name = header.pop("name", p.stem if version == "1" else None)
    counts = {"nRows": str(len(arr)), "nColumns": str(len(labels))}
    if version == "1":  # version-1 files always carry version, nRows, nColumns first
        header = {"version": version, **counts, **{k: v for k, v in header.items() if k not in counts}}
    else:  # OpenSim-4 style: keep the caller's keys and order, update counts if present
        header = {k: (counts[k] if k in counts else v) for k, v in header.items() if k != "name"}
    out = [] if name is None else [str(name)]
    out += [f"{k}={v}" for k, v in header.items()]
    out += comments
    out += ["endheader", "\t".join(labels)]
    for row in arr:
        if dtype in STORAGE_COMPONENTS:
            k = len(STORAGE_COMPONENTS[dtype])
            cells = [_fmt(row[0])] + [",".join(_fmt(v) for v in row[g:g + k]) for g in range(1, len(row), k)]
        else:
            cells = [_fmt(v) for v in row]
        out.append("\t".join(cells))
    with atomic_open(p, "w", encoding="utf-8", newline="\n") as fh:
        fh.write("\n".join(out) + "\n")
    return p


# ============================================================================ ExternalLoads
@dataclass(frozen=True)
class ExternalForce:
    """One ``<ExternalForce>`` of an OpenSim ExternalLoads file: which storage columns act on which body."""

    name: str
    applied_to_body: str
    force_expressed_in_body: str
    point_expressed_in_body: str
    force_identifier: str
    point_identifier: str
    torque_identifier: str
    data_source_name: str
    disabled: bool = False


_EF_FIELDS = ("applied_to_body", "force_expressed_in_body", "point_expressed_in_body", "force_identifier",
              "point_identifier", "torque_identifier", "data_source_name")


def read_external_loads(xml_path: str | Path) -> list[ExternalForce]:
    """Parse an ExternalLoads XML (``subject01_walk_grf.xml``) with defusedxml.

    Returns
    -------
    list of ExternalForce
        In file order, disabled ones included (``disabled=True``).  Text values are stripped;
        a missing ``force_expressed_in_body`` / ``point_expressed_in_body`` defaults to ``ground``,
        a missing torque / point identifier to ``""`` (OpenSim's defaults); a missing
        ``applied_to_body`` or ``force_identifier`` is an error.
    """
    p = Path(xml_path)
    root = parse_xml(p, max_bytes=MAX_XML_BYTES, expected="an OpenSim ExternalLoads XML")
    loads = root if root.tag == "ExternalLoads" else root.find(".//ExternalLoads")
    if loads is None:
        raise InputError(p, f"root <{root.tag}> holds no <ExternalLoads>", field="ExternalLoads")
    forces = []
    for ef in loads.iter("ExternalForce"):
        vals = {}
        for f in _EF_FIELDS:
            el = ef.find(f)
            vals[f] = (el.text or "").strip() if el is not None else None
        name = ef.get("name", "")
        for req in ("applied_to_body", "force_identifier"):
            if not vals[req]:
                raise InputError(p, f"ExternalForce {name!r} has no {req}", field=req)
        vals["force_expressed_in_body"] = vals["force_expressed_in_body"] or "ground"
        vals["point_expressed_in_body"] = vals["point_expressed_in_body"] or "ground"
        vals["point_identifier"] = vals["point_identifier"] or ""
        vals["torque_identifier"] = vals["torque_identifier"] or ""
        vals["data_source_name"] = vals["data_source_name"] or ""
        dis = ef.find("isDisabled")
        disabled = dis is not None and (dis.text or "").strip().lower() == "true"
        forces.append(ExternalForce(name=name, disabled=disabled, **{f: str(v) for f, v in vals.items()}))
    if not forces:
        raise InputError(p, "no <ExternalForce> elements", field="ExternalForce")
    return forces


def external_loads_datafile(xml_path: str | Path) -> str | None:
    """The ``<datafile>`` named by an ExternalLoads XML (stripped), or None."""
    p = Path(xml_path)
    root = parse_xml(p, max_bytes=MAX_XML_BYTES, expected="an OpenSim ExternalLoads XML")
    el = root.find(".//datafile")
    return (el.text or "").strip() or None if el is not None else None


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


def _columns(df: pd.DataFrame, prefix: str, path: Path, what: str) -> np.ndarray:
    names = [f"{prefix}{a}" for a in "xyz"]
    missing = [c for c in names if c not in df.columns]
    if missing:
        raise InputError(path, f"{what} columns {missing} missing; expected {names}", field=prefix)
    return df[names].to_numpy(dtype=float)


def load_external_loads(xml_path: str | Path, t: np.ndarray, data_file: str | Path | None = None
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
    xml_path = Path(xml_path)
    forces = read_external_loads(xml_path)
    warnings: list[str] = []
    if data_file is None:
        data_file = _external_loads_datafile(xml_path)
    data_file = Path(data_file)
    df, _ = read_storage(data_file)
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
        R = R_OPENSIM
        loads.append(AppliedLoad(ef.applied_to_body, f @ R.T, p @ R.T, m @ R.T, name=ef.name))
    if not loads:
        warnings.append(f"{xml_path.name}: no enabled ExternalForce")
    return loads, warnings


def _external_loads_datafile(xml_path: Path) -> Path:
    name = external_loads_datafile(xml_path)
    if not name:
        raise InputError(xml_path, "no <datafile>; expected the GRF storage file name", field="datafile")
    return (xml_path.parent / name).resolve()


def read_grf_trial(mot_path: str | Path, xml_path: str | Path, threshold: float = CONTACT_THRESHOLD_N) -> Trial:
    """Ground reactions of an OpenSim GRF storage, mapped to bodies by its ExternalLoads XML.

    Parameters
    ----------
    mot_path
        The GRF ``.mot`` / ``.sto`` (OpenSim frame; force N, point m, torque N·m).
    xml_path
        The ExternalLoads XML; every enabled ExternalForce expressed in ``ground`` becomes one plate.
    threshold
        N; the COP is NaN where the vertical force is below it.

    Returns
    -------
    Trial
        No markers; ``point_rate`` = ``analog_rate`` = the storage rate; one ForcePlate per
        ExternalForce in XML order with ``name`` = ``applied_to_body`` (e.g. ``calcn_r``):
        ``force`` (n, 3) N applied to that body, ``cop`` (n, 3) m, ``free_moment`` (n, 3) N·m (the
        storage torque), all rotated into gaitlab's frame; ``start_time`` the first time stamp.
    """
    mp = Path(mot_path)
    forces = [f for f in read_external_loads(xml_path) if not f.disabled]
    if not forces:
        raise InputError(xml_path, "every ExternalForce is disabled", field="isDisabled")
    df, header = read_storage(mp)
    t = df["time"].to_numpy()
    rate = rate_from_time(mp, t, rel_tol=0.1)
    plates = []
    notes = ["OpenSim frame (Y up) rotated to gaitlab", f"COP NaN where |Fz| < {threshold} N",
             f"ExternalLoads: {Path(xml_path).name}"]
    for ef in forces:
        for what in ("force_expressed_in_body", "point_expressed_in_body"):
            if getattr(ef, what) != "ground":
                raise InputError(xml_path, f"ExternalForce {ef.name!r}: {getattr(ef, what)!r}; only 'ground' is "
                                 "supported (body-fixed loads need the model's kinematics)", field=what)

        def vec(prefix: str, field: str, ef: ExternalForce = ef) -> np.ndarray:
            cols = [f"{prefix}{a}" for a in "xyz"]
            missing = [c for c in cols if c not in df.columns]
            if missing:
                raise InputError(mp, f"columns {missing} named by ExternalForce {ef.name!r} ({field}) are not in "
                                 f"the storage; columns: {list(df.columns)[:12]}", field=field)
            return df[cols].to_numpy() @ R_OPENSIM.T

        force = vec(ef.force_identifier, "force_identifier")
        if np.isnan(force).any():
            raise InputError(mp, "force has missing values", field=ef.force_identifier)
        cop = vec(ef.point_identifier, "point_identifier") if ef.point_identifier else np.full_like(force, np.nan)
        torque = vec(ef.torque_identifier, "torque_identifier") if ef.torque_identifier else np.zeros_like(force)
        cop = np.where((np.abs(force[:, 2]) >= threshold)[:, None], cop, np.nan)
        plates.append(ForcePlate(force=force, cop=cop, free_moment=torque, corners=np.full((4, 3), np.nan),
                                 rate=rate, name=ef.applied_to_body))
    return Trial(point_rate=rate, analog_rate=rate, force_plates=plates, lab_rotation=R_OPENSIM.copy(),
                 start_time=float(t[0]),
                 provenance=make_provenance(mp, "gaitlab.io.opensim.read_grf_trial", "opensim_grf", notes))


def osim_body_masses(osim_path: str | Path) -> dict[str, float]:
    """Body name -> mass (kg) from an ``.osim`` model (defusedxml; ``<Body name=...><mass>``).

    Used to check GRF trials against the model's weight; ``ground`` (no mass) is skipped.
    """
    p = Path(osim_path)
    root = parse_xml(p, max_bytes=MAX_XML_BYTES, expected="an OpenSim .osim model")
    out = {}
    for body in root.iter("Body"):
        el = body.find("mass")
        if el is None or el.text is None:
            continue
        m = parse_number(p, el.text, "mass", lo=0.0, where=f"body {body.get('name')!r}: mass ")
        out[body.get("name", "")] = m
    if not out:
        raise InputError(p, "no <Body> with <mass>", field="BodySet")
    return out
