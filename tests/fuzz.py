"""Seeded mutation fuzzing of every gaitlab reader (issue 9 §1).

Run from the repository root::

    python -m tests.fuzz --cases 10000            # `make fuzz`: all readers, counts per reader and outcome
    python -m tests.fuzz --cases 200 --reader c3d # one reader
    python -m tests.fuzz --reader osim --case 17 --seed 0 --show   # replay one case with its traceback

How a case works
----------------
A case is the triple ``(seed, reader, case)``.  ``random.Random(f"gaitlab-fuzz:{seed}:{reader}:{case}")``
picks one of the reader's seed files — the real public recordings of ``GAITLAB_DATA`` read through
:func:`gaitlab.datasets.path` (never copied into the repository), a repository fixture, or a file
derived at run time from a real recording — and one to three mutations from the reader's family
(:data:`OPS`): byte-level (truncation, flips, insertions, deletions in the header / parameter / data
regions), text (line deletion / duplication / swaps, column shuffles and deletions, numeric cells
replaced by NaN / inf / huge / negative / non-numeric text, separator and line-ending damage), XML
(tag damage, attribute damage, billion-laughs and external-entity declarations, deep nesting), TOML
(type swaps, stage names with ``..`` / ``/`` / absolute paths, input-path traversal) and C3D
(absurd declared sizes in the header words and parameter records).  The mutated bytes are written to
a temporary directory under the seed's file name and the reader is called in this process.

Outcome of a case
-----------------
``read``
    The reader returned, and :func:`check_result` accepts the object: a Trial / DataFrame / table
    whose arrays have consistent shapes and hold finite numbers, NaN only where the reader documents
    missing data (marker gaps, COP under an unloaded plate, empty table cells) and never ±inf.
``error``
    The reader raised :class:`gaitlab.errors.GaitlabError` (an ``InputError`` names the file; the CLI
    prints it as one ``gaitlab: error:`` line with exit 3).
``FAILURE``
    Any other exception, a result :func:`check_result` refuses (silent garbage), more than
    :data:`BUDGET_CPU_S` of CPU time (this process plus the reader's child processes) or
    :data:`HARD_WALL_S` of wall time (a hang, stopped by SIGALRM), or a peak resident set above
    :data:`BUDGET_BYTES` (this process, ``VmHWM`` reset before each case, or any child process,
    ``RUSAGE_CHILDREN``).  The address space is capped during a case so a runaway allocation
    becomes a ``MemoryError`` (a FAILURE) instead of an out-of-memory kill.

CPU time rather than wall time is the hang budget because the suite runs on shared 2-core machines
where wall time measures the neighbours; wall time is recorded and reported next to it.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import random
import re
import resource
import shutil
import signal
import sys
import tempfile
import time
import traceback
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent

#: Issue 9 §1 budget per case: CPU seconds (process + children) and peak resident bytes.
BUDGET_CPU_S = 2.0
BUDGET_BYTES = 1 << 30
#: Wall-clock guard (s): a case still running after this is stopped and counted as a hang.
HARD_WALL_S = 10.0
#: Extra address space allowed during a case (bytes, above the size at its start).
ADDRESS_SPACE_EXTRA = (1 << 30) + (1 << 28)
#: Watchdog of the multi-process harness: a worker silent this long is killed (s).
WATCHDOG_S = 60.0


# ============================================================================ seeds
@dataclass(frozen=True)
class SeedFile:
    """A seed: ``source`` is a registry dataset name, ``"fixture"`` (path under tests/fixtures), ``"repo"``
    (path in the repository, e.g. ``pipelines/demo.toml``) or ``"derived"`` (built at run time by
    :data:`DERIVED`); ``companions`` are unmutated files the reader also needs, as ``(dataset, file)``."""

    source: str
    file: str
    companions: tuple[tuple[str, str], ...] = ()
    #: Symlinks made beside the mutated copy (name relative to it -> path relative to the repository), so
    #: relative paths inside a repository pipeline file still resolve.
    links: tuple[tuple[str, str], ...] = ()
    #: The seed names registry datasets inside (a pipeline file): usable only when GAITLAB_DATA is set.
    needs_data: bool = False

    @property
    def label(self) -> str:
        return f"{self.source}/{self.file}"


def _registry_path(dataset: str, file: str) -> Path | None:
    from gaitlab import datasets

    try:
        return datasets.path(dataset, file)
    except Exception:  # noqa: BLE001 - DatasetMissing / unknown: the seed is unavailable
        return None


def _derived_mvnx(dest: Path) -> Path | None:
    """An MVNX written by gaitlab.io.mvnx.write_mvnx from the real gaitkit (Fukuchi 2018) trial:
    landmark positions as segment origins, sagittal angles as joint angles, heel-height contacts."""
    from gaitlab.io.mvnx import MvnxRecording, write_mvnx
    from gaitlab.io.tables import read_gaitkit_json

    src = _registry_path("gaitkit", "example_healthy.json")
    if src is None:
        return None
    tr = read_gaitkit_json(src)
    n = min(90, tr.n_frames)
    names = [k for k, v in tr.markers.items() if np.isfinite(v[:n]).all()][:8]
    pos = np.stack([tr.markers[k][:n] for k in names], axis=1)
    joints = [k for k, v in tr.model_outputs.items() if np.isfinite(v[:n]).all()][:6]
    angles = {j: np.column_stack([np.zeros(n), np.zeros(n), np.ravel(tr.model_outputs[j][:n, -1])
                                  if tr.model_outputs[j].ndim > 1 else tr.model_outputs[j][:n]]) for j in joints}
    z = pos[:, :, 2]
    contact = z < np.percentile(z, 40, axis=0)
    contacts = ["LeftFoot_Heel", "LeftFoot_Toe", "RightFoot_Heel", "RightFoot_Toe"]
    flags = {c: contact[:, i % len(names)] for i, c in enumerate(contacts)}
    quat = np.zeros((n, len(names), 4))
    quat[..., 0] = 1.0
    rec = MvnxRecording(frame_rate=float(tr.point_rate), segments=["Pelvis"] + names[1:], joints=joints,
                        contacts=contacts, time=np.arange(n) / tr.point_rate, frame_index=np.arange(n),
                        position=pos, orientation=quat, joint_angles=angles, foot_contacts=flags,
                        center_of_mass=pos.mean(axis=1), version="4", subject_label="fukuchi2018")
    return write_mvnx(dest / "gaitkit_derived.mvnx", rec)


_PIPELINE_BODY = """\
# gaitlab pipeline (fuzz seed): real registry inputs, one relative path, every option kind
[pipeline]
name = "fuzz-{tag}"

[subject]
mass = 74.0
height = 1.76

[inputs]
{inputs}
notes = "notes.txt"

[stages.ingest]
input = "trial"
fz_threshold = 20.0

[stages.phases]
input = "ingest"

[stages.stiffness]
input = "phases"
phases = "@phases"

[stages.stability_mos]
stage = "stability"
input = "ingest"
window = 4

[stages.report]
"""


def _derived_pipeline(dest: Path, tag: str, inputs: str) -> Path:
    (dest / "notes.txt").write_text("fuzz seed companion\n")
    p = dest / f"pipeline_{tag}.toml"
    p.write_text(_PIPELINE_BODY.format(tag=tag, inputs=inputs))
    return p


DERIVED: dict[str, Callable[[Path], Path | None]] = {
    "gaitkit_derived.mvnx": _derived_mvnx,
    "pipeline_pig.toml": lambda d: _derived_pipeline(
        d, "pig", 'trial = { dataset = "btkdata", file = "PiG/PiG_Motion3_FF.c3d" }\n'
                  'imu = { dataset = "xsens_opensense" }'),
    "pipeline_trc.toml": lambda d: _derived_pipeline(
        d, "trc", 'trial = { dataset = "opensim", file = "gait2354/subject01_walk1.trc" }'),
}


# ============================================================================ result checks
class Garbage(Exception):
    """A reader returned something that is not a correct read."""


def _arr(name: str, a: Any, shape: tuple[int | None, ...] | None = None, nan_ok: bool = True) -> np.ndarray:
    a = np.asarray(a)
    if a.dtype.kind not in "fiub":
        raise Garbage(f"{name}: dtype {a.dtype}; expected numbers")
    if shape is not None:
        if a.ndim != len(shape) or any(s is not None and s != d for s, d in zip(shape, a.shape, strict=True)):
            raise Garbage(f"{name}: shape {a.shape}; expected {shape}")
    if a.dtype.kind == "f":
        if np.isinf(a).any():
            raise Garbage(f"{name}: holds +-inf")
        if not nan_ok and np.isnan(a).any():
            raise Garbage(f"{name}: holds NaN where the reader documents none")
    return a


def _positive(name: str, v: Any) -> None:
    try:
        ok = math.isfinite(float(v)) and float(v) > 0
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise Garbage(f"{name} = {v!r}; expected a finite number > 0")


def check_trial(tr: Any) -> None:
    """Shapes and values of a Trial (see the module docstring for what NaN may mean)."""
    _positive("point_rate", tr.point_rate)
    n = tr.n_frames
    for k, m in tr.markers.items():
        _arr(f"marker {k}", m, (n, 3))
    for k, m in tr.model_outputs.items():
        a = _arr(f"model output {k}", m)
        if a.shape[:1] != (n,):
            raise Garbage(f"model output {k}: {a.shape[0] if a.ndim else 0} rows; expected {n} frames")
    lengths = {np.asarray(v).shape for v in tr.analogs.values()}
    if tr.analogs:
        _positive("analog_rate", tr.analog_rate)
        if len(lengths) != 1 or len(next(iter(lengths))) != 1:
            raise Garbage(f"analog channels of shapes {sorted(lengths)}; expected one 1-D length")
        for k, v in tr.analogs.items():
            _arr(f"analog {k}", v)
    for i, fp in enumerate(tr.force_plates):
        _positive(f"plate {i} rate", fp.rate)
        f = _arr(f"plate {i} force", fp.force, (None, 3), nan_ok=False)
        _arr(f"plate {i} cop", fp.cop, (f.shape[0], 3))
        _arr(f"plate {i} free_moment", fp.free_moment, (f.shape[0], 3))
        _arr(f"plate {i} corners", fp.corners, (4, 3))
    for e in tr.events:
        if not math.isfinite(float(e.time)):
            raise Garbage(f"event {e.label!r} at t = {e.time!r}; expected a finite time")
    r = _arr("lab_rotation", tr.lab_rotation, (3, 3), nan_ok=False)
    if abs(abs(np.linalg.det(r)) - 1) > 1e-6:
        raise Garbage(f"lab_rotation det {np.linalg.det(r):.6g}; expected +-1")
    if not math.isfinite(float(tr.start_time)):
        raise Garbage(f"start_time {tr.start_time!r}")
    for what in ("mass", "height"):
        v = getattr(tr.subject, what)
        if v is not None:
            _positive(f"subject {what}", v)


def check_frame(df: Any, name: str = "table") -> None:
    """A pandas DataFrame: at least one row, numeric columns free of +-inf and of the int64 minimum (the
    value a NaN / overflowing float becomes when cast to an integer)."""
    if len(df) == 0:
        raise Garbage(f"{name}: 0 rows; expected data or an error")
    num = df.select_dtypes(include=[np.number])
    if num.shape[1] == 0:
        raise Garbage(f"{name}: no numeric column")
    for c in num.columns:
        col = num[c].to_numpy()
        if col.dtype.kind == "i" and col.size and col.min() == np.iinfo(col.dtype).min:
            raise Garbage(f"{name}: column {c} holds {col.min()} (overflowed integer cast)")
    _arr(name, num.to_numpy(dtype=float))


def check_gaitmap_events(df: Any) -> None:
    """gaitmap stride lists hold non-negative sample indices (reader docstring) and times >= 0 s."""
    num = df.select_dtypes(include=[np.number])
    if (num.to_numpy(dtype=float) < 0).any():
        raise Garbage("negative sample index / time in a stride list")


def check_osim(m: Any) -> None:
    """An OsimModel: finite gravity, masses >= 0, finite inertial properties, coordinate defaults."""
    _arr("gravity", m.gravity, (3,), nan_ok=False)
    if not m.bodies:
        raise Garbage("no bodies")
    for b in m.bodies.values():
        if not (math.isfinite(b.mass) and b.mass >= 0):
            raise Garbage(f"body {b.name} mass {b.mass!r}")
        _arr(f"body {b.name} mass_center", b.mass_center, (3,), nan_ok=False)
        _arr(f"body {b.name} inertia", b.inertia, (3, 3), nan_ok=False)
    for j in m.joints:
        for fr in (j.parent, j.child):
            _arr(f"joint {j.name} frame {fr.name} translation", fr.translation, (3,), nan_ok=False)
            _arr(f"joint {j.name} frame {fr.name} orientation", fr.orientation, (3,), nan_ok=False)
        for ax in j.axes:
            _arr(f"joint {j.name} axis {ax.name}", ax.axis, (3,), nan_ok=False)
    for c in m.coordinates.values():
        if not math.isfinite(c.default):
            raise Garbage(f"coordinate {c.name} default {c.default!r}")


def check_pipeline(pl: Any) -> None:
    """A loaded Pipeline: stage names are safe folder names, inputs exist."""
    from gaitlab.pipeline import _NAME_RE

    if not pl.stages:
        raise Garbage("no stages")
    for s in pl.stages:
        if not _NAME_RE.match(s.name) or s.name in (".", ".."):
            raise Garbage(f"stage name {s.name!r} accepted; it would leave the output directory")
    for k, p in pl.inputs.items():
        if not Path(p).exists():
            raise Garbage(f"input {k} -> {p} does not exist")


def check_result(obj: Any) -> None:
    """Raise :class:`Garbage` unless ``obj`` is a correct read (Trial, DataFrame, Storage table, dict of
    DataFrames, ExternalForce list, OsimModel, IDSetup or Pipeline)."""
    import pandas as pd

    from gaitlab.trial import Trial

    if isinstance(obj, Trial):
        check_trial(obj)
    elif isinstance(obj, pd.DataFrame):
        check_frame(obj)
    elif isinstance(obj, tuple) and len(obj) == 2 and isinstance(obj[0], pd.DataFrame):
        check_frame(obj[0], "storage")
        if "time" in obj[0] and not np.isfinite(obj[0]["time"].to_numpy(dtype=float)).all():
            raise Garbage("storage time column not finite")
    elif isinstance(obj, dict) and obj and all(isinstance(v, pd.DataFrame) for v in obj.values()):
        for k, v in obj.items():
            check_frame(v, str(k))
    elif isinstance(obj, list) and obj and all(type(ef).__name__ == "ExternalForce" for ef in obj):
        for ef in obj:
            if not ef.applied_to_body or not ef.force_identifier:
                raise Garbage(f"ExternalForce {ef.name!r} without body / force identifier")
    elif type(obj).__name__ == "IDSetup":
        t0, t1 = obj.time_range
        if math.isnan(t0) or math.isnan(t1) or t0 > t1:
            raise Garbage(f"time_range {obj.time_range}")
        if obj.cutoff is not None and not (math.isfinite(obj.cutoff) and obj.cutoff >= 0):
            raise Garbage(f"cutoff {obj.cutoff!r}")
    elif type(obj).__name__ == "OsimModel":
        check_osim(obj)
    elif type(obj).__name__ == "Pipeline":
        check_pipeline(obj)
    else:
        raise Garbage(f"unexpected result type {type(obj).__name__}")


# ============================================================================ mutations
#: Replacements for numeric cells / values.
BAD_NUMBERS = ("nan", "NaN", "inf", "-inf", "Infinity", "1e308", "1e400", "-1e400", "-1", "0", "-0", "1e-320",
               "99999999999999999999999", "-99999999", "abc", "", "1,5", "0x1F", "--1", "1e", "1_0", "\u0661\u0662",
               "+-3", " ", "None", "true", "1.2.3", "NUL\x00", "4294967296", "-2147483649")
_NUM_RE = re.compile(rb"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def _choice_bad(rng: random.Random) -> bytes:
    return rng.choice(BAD_NUMBERS).encode("utf-8")


def _lines(data: bytes) -> list[bytes]:
    return data.splitlines(keepends=True)


def _header_count(lines: list[bytes]) -> int:
    """Lines before the first line that is mostly numeric (the header region of a text file)."""
    for i, ln in enumerate(lines[:200]):
        toks = ln.split()
        if len(toks) >= 2 and sum(bool(_NUM_RE.fullmatch(t.strip(b",;"))) for t in toks) >= 0.8 * len(toks):
            return i
    return min(len(lines), 10)


def _region(rng: random.Random, lines: list[bytes]) -> tuple[int, int]:
    h = _header_count(lines)
    if rng.random() < 0.45 and h > 0:
        return 0, h
    return (h, len(lines)) if h < len(lines) else (0, len(lines))


# ----------------------------------------------------------------------------- byte level
Span = tuple[int, int] | None


def op_truncate(rng: random.Random, data: bytes) -> tuple[bytes, str]:
    if not data:
        return data, "truncate (empty)"
    cut = rng.randrange(len(data)) if rng.random() < 0.7 else rng.randrange(min(len(data), 2048))
    return data[:cut], f"truncate at {cut}/{len(data)}"


def _span(rng: random.Random, n: int, region: tuple[int, int] | None = None) -> int:
    lo, hi = region or (0, n)
    hi = max(lo + 1, min(hi, n))
    return rng.randrange(lo, hi) if n else 0


def op_flip(rng: random.Random, data: bytes, region: Span = None, what: str = "") -> tuple[bytes, str]:
    b = bytearray(data)
    if not b:
        return data, "flip (empty)"
    k = rng.choice((1, 2, 4, 8, 32, 128))
    start = _span(rng, len(b), region)
    for _ in range(k):
        i = min(len(b) - 1, start + rng.randrange(256))
        b[i] = rng.randrange(256)
    return bytes(b), f"flip {k} bytes near {start}{what}"


def op_insert(rng: random.Random, data: bytes, region: Span = None, what: str = "") -> tuple[bytes, str]:
    at = _span(rng, len(data), region)
    k = rng.choice((1, 3, 17, 512, 4096))
    junk = bytes(rng.randrange(256) for _ in range(k))
    return data[:at] + junk + data[at:], f"insert {k} random bytes at {at}{what}"


def op_delete(rng: random.Random, data: bytes, region: Span = None, what: str = "") -> tuple[bytes, str]:
    at = _span(rng, len(data), region)
    k = rng.choice((1, 2, 7, 64, 511, 4096))
    return data[:at] + data[at + k:], f"delete {k} bytes at {at}{what}"


def op_encoding(rng: random.Random, data: bytes) -> tuple[bytes, str]:
    kind = rng.choice(("nul", "invalid-utf8", "bom", "utf16"))
    at = _span(rng, len(data))
    if kind == "nul":
        return data[:at] + b"\x00" * rng.choice((1, 64)) + data[at:], f"NUL bytes at {at}"
    if kind == "invalid-utf8":
        return data[:at] + b"\xff\xfe\xc3\x28\x80" + data[at:], f"invalid UTF-8 at {at}"
    if kind == "bom":
        return b"\xef\xbb\xbf" + data, "UTF-8 BOM prepended"
    try:
        return data.decode("utf-8").encode("utf-16"), "re-encoded as UTF-16"
    except UnicodeDecodeError:
        return b"\xff\xfe" + data, "UTF-16 BOM prepended"


def op_empty(rng: random.Random, data: bytes) -> tuple[bytes, str]:
    return rng.choice((b"", b"\n", b"   \n\n", b"\t")), "emptied"


# ----------------------------------------------------------------------------- text level
def op_lines(rng: random.Random, data: bytes) -> tuple[bytes, str]:
    lines = _lines(data)
    if len(lines) < 2:
        return op_truncate(rng, data)
    lo, hi = _region(rng, lines)
    i = rng.randrange(lo, max(lo + 1, hi))
    kind = rng.choice(("delete", "duplicate", "swap", "delete-block", "blank", "keep-header", "reverse"))
    if kind == "delete":
        del lines[i]
    elif kind == "duplicate":
        lines.insert(i, lines[i])
    elif kind == "swap":
        j = rng.randrange(len(lines))
        lines[i], lines[j] = lines[j], lines[i]
    elif kind == "delete-block":
        del lines[i:i + rng.choice((3, 50, 500))]
    elif kind == "blank":
        lines.insert(i, rng.choice((b"\n", b"\t\t\n", b"  \n", b"#\n", b"//\n")))
    elif kind == "keep-header":
        lines = lines[:_header_count(lines) + rng.choice((0, 1))]
    else:
        h = _header_count(lines)
        lines = lines[:h] + lines[h:][::-1]
    return b"".join(lines), f"lines {kind} at {i}"


def _sep(line: bytes) -> bytes | None:
    for s in (b"\t", b",", b";"):
        if line.count(s) >= 2:
            return s
    return None


def op_columns(rng: random.Random, data: bytes) -> tuple[bytes, str]:
    lines = _lines(data)
    h = _header_count(lines)
    body = [ln for ln in lines[h:] if ln.strip()]
    if not body:
        return op_lines(rng, data)
    sep = _sep(body[0])
    kind = rng.choice(("swap", "drop", "drop-one-cell", "add-cell", "header-only-swap"))
    start = h if kind != "header-only-swap" else max(0, h - 1)
    stop = len(lines) if kind != "header-only-swap" else h
    cells0 = body[0].rstrip(b"\r\n").split(sep)
    a, b = rng.randrange(len(cells0)), rng.randrange(len(cells0))
    one = rng.randrange(start, max(start + 1, stop))
    out = list(lines)
    for i in range(start, min(stop, len(lines))):
        ln = lines[i]
        end = ln[len(ln.rstrip(b"\r\n")):]
        cells = ln.rstrip(b"\r\n").split(sep)
        if kind in ("swap", "header-only-swap") and max(a, b) < len(cells):
            cells[a], cells[b] = cells[b], cells[a]
        elif kind == "drop" and a < len(cells):
            del cells[a]
        elif kind == "drop-one-cell" and i == one and a < len(cells):
            del cells[a]
        elif kind == "add-cell" and i == one:
            cells.insert(a, b"1.0")
        out[i] = (sep or b" ").join(cells) + end
    return b"".join(out), f"columns {kind} {a}/{b} from line {start}"


def op_numeric(rng: random.Random, data: bytes) -> tuple[bytes, str]:
    lines = _lines(data)
    if not lines:
        return op_empty(rng, data)
    lo, hi = _region(rng, lines)
    k = rng.choice((1, 1, 3, 20))
    bad = _choice_bad(rng)
    done = []
    for _ in range(k):
        i = rng.randrange(lo, max(lo + 1, hi))
        i = min(i, len(lines) - 1)
        ms = list(_NUM_RE.finditer(lines[i]))
        if not ms:
            continue
        m = rng.choice(ms)
        lines[i] = lines[i][:m.start()] + bad + lines[i][m.end():]
        done.append(i)
    return b"".join(lines), f"numbers -> {bad.decode('utf-8', 'replace')!r} on lines {done[:5]}"


def op_separators(rng: random.Random, data: bytes) -> tuple[bytes, str]:
    kind = rng.choice(("tabs-to-spaces", "commas-to-semicolons", "crlf", "cr-only", "join-lines", "decimal-comma"))
    if kind == "tabs-to-spaces":
        return data.replace(b"\t", b" "), kind
    if kind == "commas-to-semicolons":
        return data.replace(b",", b";"), kind
    if kind == "crlf":
        return data.replace(b"\n", b"\r\n"), kind
    if kind == "cr-only":
        return data.replace(b"\n", b"\r"), kind
    if kind == "join-lines":
        lines = _lines(data)
        i = rng.randrange(max(1, len(lines) - 1))
        if i + 1 < len(lines):
            lines[i] = lines[i].rstrip(b"\r\n") + b"\t"
        return b"".join(lines), f"{kind} at {i}"
    return re.sub(rb"(\d)\.(\d)", rb"\1,\2", data), kind


# ----------------------------------------------------------------------------- XML
_ROOT_RE = re.compile(rb"<([A-Za-z_][\w:.-]*)")
_TEXT_RE = re.compile(rb">([^<>\s][^<>]*)<")
_ATTR_RE = re.compile(rb'(?<=\s)([\w:.-]+)="([^"]*)"')  # anchored: no quadratic scan of long runs


def _after_prolog(data: bytes) -> int:
    m = re.match(rb"\s*(?:\xef\xbb\xbf)?<\?xml[^>]*\?>", data)
    return m.end() if m else 0


def _root_name(data: bytes) -> bytes:
    for m in _ROOT_RE.finditer(data):
        if data[m.start() + 1:m.start() + 2] not in (b"?", b"!"):
            return m.group(1)
    return b"root"


def _inject_reference(data: bytes, ref: bytes) -> bytes:
    m = _TEXT_RE.search(data)
    if m:
        return data[:m.start(1)] + ref + data[m.start(1):]
    i = data.rfind(b"</")
    return data[:i] + ref + data[i:] if i > 0 else data + ref


def op_xml_entities(rng: random.Random, data: bytes) -> tuple[bytes, str]:
    root = _root_name(data)
    kind = rng.choice(("billion-laughs", "external-entity", "external-dtd", "parameter-entity", "quadratic"))
    if kind == "billion-laughs":
        ents = [b'<!ENTITY lol "lol">']
        ents += [b'<!ENTITY lol%d "%s">' % (i, b"".join(b"&lol%d;" % (i - 1) if i > 1 else b"&lol;"
                                                         for _ in range(10))) for i in range(1, 10)]
        dtd, ref = b"<!DOCTYPE " + root + b" [" + b"".join(ents) + b"]>", b"&lol9;"
    elif kind == "external-entity":
        dtd, ref = b'<!DOCTYPE ' + root + b' [<!ENTITY xxe SYSTEM "file:///etc/passwd">]>', b"&xxe;"
    elif kind == "external-dtd":
        dtd, ref = b'<!DOCTYPE ' + root + b' SYSTEM "http://127.0.0.1:9/evil.dtd">', b""
    elif kind == "parameter-entity":
        dtd, ref = b'<!DOCTYPE ' + root + b' [<!ENTITY % p SYSTEM "file:///etc/passwd"> %p;]>', b""
    else:
        dtd = b'<!DOCTYPE ' + root + b' [<!ENTITY a "' + b"x" * 50000 + b'">]>'
        ref = b"&a;" * 2000
    at = _after_prolog(data)
    out = data[:at] + dtd + data[at:]
    return (_inject_reference(out, ref) if ref else out), f"XML {kind}"


def op_xml_tags(rng: random.Random, data: bytes) -> tuple[bytes, str]:
    kind = rng.choice(("drop-close", "rename-open", "drop-element", "duplicate-element", "attribute",
                       "namespace", "deep-nesting", "text"))
    if kind == "drop-close":
        ms = list(re.finditer(rb"</[^>]+>", data))
        if ms:
            m = rng.choice(ms)
            return data[:m.start()] + data[m.end():], f"XML drop {m.group().decode('latin-1')}"
    if kind == "rename-open":
        ms = [m for m in _ROOT_RE.finditer(data)]
        if ms:
            m = rng.choice(ms)
            return data[:m.start(1)] + b"x" + data[m.start(1):], f"XML rename <{m.group(1).decode('latin-1')}>"
    if kind in ("drop-element", "duplicate-element"):
        ms = list(re.finditer(rb"<([A-Za-z_][\w.-]*)(?:\s[^<>]*)?(?:/>|>[^<]*</\1>)", data))
        if ms:
            m = rng.choice(ms)
            rep = b"" if kind == "drop-element" else m.group() * rng.choice((2, 3))
            return data[:m.start()] + rep + data[m.end():], f"XML {kind} <{m.group(1).decode('latin-1')}>"
    if kind == "attribute":
        ms = list(_ATTR_RE.finditer(data))
        if ms:
            m = rng.choice(ms)
            bad = rng.choice(BAD_NUMBERS[:20]).encode() if rng.random() < 0.7 else b"&amp;<"
            return data[:m.start(2)] + bad + data[m.end(2):], f"XML @{m.group(1).decode('latin-1')} -> {bad!r}"
    if kind == "namespace":
        return data.replace(b"xmlns=", b"xmlns:bad=", 1), "XML namespace renamed"
    if kind == "deep-nesting":
        depth = rng.choice((1000, 100000))
        return _inject_reference(data, b"<a>" * depth + b"</a>" * depth), f"XML {depth} nested elements"
    ms = list(_TEXT_RE.finditer(data))
    if ms:
        m = rng.choice(ms)
        bad = _choice_bad(rng)
        return data[:m.start(1)] + bad + data[m.end(1):], f"XML text -> {bad!r}"
    return op_flip(rng, data)


# ----------------------------------------------------------------------------- TOML
_TOML_KV = re.compile(rb"^(\s*)([\w.\"-]+)(\s*=\s*)(.+)$", re.M)
_TOML_SECTION = re.compile(rb"^\[stages\.([^\]]+)\]", re.M)
TOML_VALUES = (b"[1, 2]", b"{ a = 1 }", b"true", b"3", b'"x"', b"inf", b"nan", b"-1", b'""', b'"@nope"',
               b'"@ingest"', b"1979-05-27", b"[[1], [2]]", b'"/etc/passwd"', b'"../../../../etc/passwd"',
               b'{ dataset = "btkdata", file = "../../../etc/passwd" }', b'{ dataset = ["btkdata"] }',
               b'{ dataset = "btkdata", file = ["PiG/PiG_Motion3_FF.c3d"] }', b'{ dataset = "no_such_set" }',
               b'{ file = "x" }', b"99999999999999999999", b'"\\u0000"', b"[" * 200 + b"]" * 200)
STAGE_NAMES = (b'".."', b'"../evil"', b'"a/b"', b'"/abs/path"', b'"."', b'"x\\u0000y"', b'"\\u00e9t\\u00e9"',
               b'"' + b"a" * 300 + b'"', b'""', b'"-dash"', b'"C:\\\\evil"', b'"..\\\\evil"', b'"ok name"')


def op_toml(rng: random.Random, data: bytes) -> tuple[bytes, str]:
    kind = rng.choice(("value", "value", "stage-name", "top-level", "section", "duplicate"))
    if kind == "value":
        ms = list(_TOML_KV.finditer(data))
        if ms:
            m = rng.choice(ms)
            v = rng.choice(TOML_VALUES)
            return data[:m.start(4)] + v + data[m.end(4):], f"TOML {m.group(2).decode("latin-1")} = {v[:60]!r}"
    if kind == "stage-name":
        ms = list(_TOML_SECTION.finditer(data))
        if ms:
            m = rng.choice(ms)
            v = rng.choice(STAGE_NAMES)
            return data[:m.start(1)] + v + data[m.end(1):], f"TOML stage name {v[:40]!r}"
    if kind == "top-level":
        v = rng.choice((b"pipeline = 3", b"inputs = \"x\"", b"subject = [1]", b"stages = 5", b"stages = []",
                        b"[stages]\n", b"[[stages]]\nx = 1", b"[inputs.trial]\ndataset = 3"))
        return v + b"\n" + data, f"TOML prepend {v!r}"
    if kind == "section":
        ms = list(re.finditer(rb"^\[[^\]]+\]\s*$", data, re.M))
        if ms:
            m = rng.choice(ms)
            return data[:m.start()] + data[m.end():], f"TOML drop header {m.group().strip().decode("latin-1")}"
    lines = _lines(data)
    if not lines:
        return op_empty(rng, data)
    i = rng.randrange(len(lines))
    lines.insert(i, lines[i])
    return b"".join(lines), f"TOML duplicate line {i}"


# ----------------------------------------------------------------------------- C3D
def _c3d_regions(data: bytes) -> dict[str, tuple[int, int]]:
    pblock = data[0] if data else 2
    pstart = max(512, (pblock - 1) * 512) if pblock >= 1 else 512
    nblocks = data[pstart + 2] if len(data) > pstart + 2 else 1
    dstart = pstart + max(1, nblocks) * 512
    return {"header": (0, 512), "parameters": (pstart, min(len(data), dstart)), "data": (dstart, len(data))}


def _c3d_param_records(data: bytes) -> list[tuple[int, int, int]]:
    """(offset, name length, group id) of each record of the parameter section (little-endian walk)."""
    reg = _c3d_regions(data)["parameters"]
    off, end, out = reg[0] + 4, reg[1], []
    while off + 4 < end and len(out) < 2000:
        nlen = abs(int.from_bytes(data[off:off + 1], "little", signed=True))
        gid = int.from_bytes(data[off + 1:off + 2], "little", signed=True)
        if nlen == 0:
            break
        out.append((off, nlen, gid))
        nxt = int.from_bytes(data[off + 2 + nlen:off + 4 + nlen], "little", signed=True)
        if nxt <= 0:
            break
        off = off + 2 + nlen + nxt
    return out


def op_c3d_header(rng: random.Random, data: bytes) -> tuple[bytes, str]:
    b = bytearray(data)
    if len(b) < 512:
        return op_flip(rng, data)
    kind = rng.choice(("word", "word", "float", "param-block", "key"))
    if kind == "word":
        off = rng.choice((2, 4, 6, 8, 10, 16, 18))
        v = rng.choice((0, 1, 0x7FFF, 0xFFFF, 0x8000, rng.randrange(65536)))
        b[off:off + 2] = v.to_bytes(2, "little")
        return bytes(b), f"C3D header word @{off} = {v}"
    if kind == "float":
        off = rng.choice((12, 20))
        v = rng.choice((float("nan"), float("inf"), -float("inf"), 0.0, -1.0, 1e38, 1e-38, rng.uniform(-1e6, 1e6)))
        b[off:off + 4] = np.float32(v).tobytes()
        return bytes(b), f"C3D header float @{off} = {v}"
    if kind == "param-block":
        v = rng.choice((0, 1, 3, 255, rng.randrange(256)))
        b[0] = v
        return bytes(b), f"C3D header parameter block = {v}"
    v = rng.randrange(256)
    b[1] = v
    return bytes(b), f"C3D header key byte = {v}"


def op_c3d_parameters(rng: random.Random, data: bytes) -> tuple[bytes, str]:
    b = bytearray(data)
    reg = _c3d_regions(data)["parameters"]
    recs = [r for r in _c3d_param_records(data) if r[2] > 0]
    kind = rng.choice(("dims", "dims", "type", "next", "value", "processor", "blocks"))
    if kind == "processor" and reg[0] + 3 < len(b):
        v = rng.choice((0, 83, 84, 85, 86, 87, 255))
        b[reg[0] + 3] = v
        return bytes(b), f"C3D processor byte = {v}"
    if kind == "blocks" and reg[0] + 2 < len(b):
        v = rng.choice((0, 1, 2, 100, 255))
        b[reg[0] + 2] = v
        return bytes(b), f"C3D parameter block count = {v}"
    if not recs:
        return op_flip(rng, data, reg, " (parameters)")
    off, nlen, gid = rng.choice(recs)
    name = bytes(b[off + 2:off + 2 + nlen]).decode("latin-1")
    t = off + 4 + nlen  # type byte
    if t + 2 >= len(b):
        return op_truncate(rng, data)
    if kind == "next":
        v = rng.choice((0, -1, -32768, 32767, 1))
        b[off + 2 + nlen:off + 4 + nlen] = v.to_bytes(2, "little", signed=True)
        return bytes(b), f"C3D param {name}: next offset = {v}"
    if kind == "type":
        v = rng.choice((-1, 0, 3, 5, 100, -128))
        b[t] = v & 0xFF
        return bytes(b), f"C3D param {name}: type = {v}"
    ndims = b[t + 1]
    if kind == "dims":
        if ndims == 0 or rng.random() < 0.3:
            v = rng.choice((7, 255, 16))
            b[t + 1] = v
            return bytes(b), f"C3D param {name}: ndims = {v}"
        j = rng.randrange(ndims)
        v = rng.choice((0, 255, 128, 1))
        if t + 2 + j < len(b):
            b[t + 2 + j] = v
        return bytes(b), f"C3D param {name}: dim {j} = {v}"
    vstart = t + 2 + ndims
    typ = int.from_bytes(b[t:t + 1], "little", signed=True)
    width = max(1, abs(typ))
    vals = {1: (0x7F, 0xFF), 2: (0x7FFF, 0xFFFF, 0, 0x8000), 4: (float("nan"), float("inf"), 1e30, -1e30, 0.0)}
    v = rng.choice(vals.get(width, (0,)))
    if width == 4:
        raw = np.float32(v).tobytes()
    else:
        raw = int(v).to_bytes(width, "little")
    b[vstart:vstart + width] = raw
    return bytes(b), f"C3D param {name}: first value = {v}"


def op_c3d_bytes(rng: random.Random, data: bytes) -> tuple[bytes, str]:
    regions = _c3d_regions(data)
    where = rng.choice(tuple(regions))
    op = rng.choice((op_flip, op_flip, op_insert, op_delete))
    return op(rng, data, regions[where], f" ({where})")


# ----------------------------------------------------------------------------- families
Op = Callable[[random.Random, bytes], tuple[bytes, str]]
_BYTES: tuple[Op, ...] = (op_truncate, op_flip, op_insert, op_delete, op_encoding)
_TEXT: tuple[Op, ...] = _BYTES + (op_lines, op_lines, op_columns, op_columns, op_numeric, op_numeric, op_numeric,
                                  op_separators, op_empty)
#: Mutation families by file kind.
OPS: dict[str, tuple[Op, ...]] = {
    "c3d": (op_truncate, op_truncate, op_c3d_bytes, op_c3d_bytes, op_c3d_bytes, op_c3d_header, op_c3d_header,
            op_c3d_parameters, op_c3d_parameters, op_c3d_parameters, op_empty),
    "text": _TEXT,
    "json": _BYTES + (op_numeric, op_numeric, op_lines, op_empty),
    "xml": _BYTES + (op_numeric, op_lines, op_xml_entities, op_xml_entities, op_xml_tags, op_xml_tags, op_xml_tags),
    "toml": _BYTES + (op_lines, op_numeric, op_toml, op_toml, op_toml, op_toml),
}


def mutate(rng: random.Random, data: bytes, kind: str) -> tuple[bytes, list[str]]:
    """Apply one to three mutations of the ``kind`` family; returns the bytes and what was done."""
    n = rng.choice((1, 1, 1, 2, 3))
    done = []
    for _ in range(n):
        data, what = rng.choice(OPS[kind])(rng, data)
        done.append(what)
    return data, done


# ============================================================================ readers
@dataclass(frozen=True)
class Reader:
    """A reader under test: ``call(mutated_path, companion_paths)`` returns what the reader returns."""

    name: str
    kind: str
    seeds: tuple[SeedFile, ...]
    call: Callable[[Path, list[Path]], Any]
    #: Extra reader-specific check of a read (raises Garbage), after :func:`check_result`.
    check: Callable[[Any], None] | None = None


def _c3d(p: Path, _: list[Path]) -> Any:
    from gaitlab.io.c3d import read_c3d

    return read_c3d(p)


def _import(module: str, attr: str) -> Callable[[Path, list[Path]], Any]:
    def call(p: Path, _: list[Path]) -> Any:
        import importlib

        return getattr(importlib.import_module(module), attr)(p)

    call.__name__ = f"{module}.{attr}"
    return call


def _grf(p: Path, comp: list[Path]) -> Any:
    from gaitlab.io.opensim import read_grf_trial

    return read_grf_trial(comp[0], p)


def _cortex(p: Path, comp: list[Path]) -> Any:
    from gaitlab.io.cortex import read_cortex

    return read_cortex(comp[0], p)


def _s(ds: str, *files: str, comp: tuple[tuple[str, str], ...] = ()) -> tuple[SeedFile, ...]:
    return tuple(SeedFile(ds, f, comp) for f in files)


_C3D = ("c3d.org/sample01/Eb015pi.c3d", "c3d.org/sample01/Eb015pr.c3d", "c3d.org/sample09/PlugInC3D.c3d",
        "c3d.org/sample10/type-2a.c3d", "c3d.org/sample10/type-4a.c3d", "others/Gait.c3d", "PiG/PiG_Motion3_FF.c3d")

READERS: dict[str, Reader] = {r.name: r for r in (
    Reader("c3d", "c3d", _s("btkdata", *_C3D) + _s("kineticstoolkit", "Qualisys.c3d"), _c3d),
    Reader("trc", "text", _s("opensim", "gait2354/subject01_walk1.trc", "gait2354/subject01_static.trc")
           + _s("bmc", "walk1.trc"), _import("gaitlab.io.opensim", "read_trc")),
    Reader("storage", "text", _s("opensim", "gait10dof18musc/subject01_walk_IK.mot",
                                 "gait10dof18musc/subject01_walk_ID.sto", "gait2354/subject01_walk1_grf.mot",
                                 "gait2354/inverse_dynamics.sto", "opensense/walking_orientations.sto"),
           _import("gaitlab.io.opensim", "read_storage")),
    Reader("external_loads", "xml",
           _s("opensim", "gait10dof18musc/subject01_walk_grf.xml",
              comp=(("opensim", "gait10dof18musc/subject01_walk_grf.mot"),))
           + _s("opensim", "gait2354/subject01_walk1_grf.xml", comp=(("opensim", "gait2354/subject01_walk1_grf.mot"),)),
           _grf),
    Reader("cortex_forces", "text", _s("bmc", "walk1.forces", comp=(("bmc", "walk1.trc"),)), _cortex),
    Reader("osim", "xml", _s("opensim", "gait10dof18musc/subject01.osim", "gait2354/subject01_simbody.osim"),
           _import("gaitlab.io.osim", "read_osim")),
    Reader("id_setup", "xml", _s("opensim", "gait10dof18musc/walk_Setup_ID.xml",
                                 "gait2354/subject01_Setup_InverseDynamics.xml"),
           _import("gaitlab.io.osim", "read_id_setup")),
    Reader("mvnx", "xml", (SeedFile("fixture", "mvnx/minimal.mvnx"), SeedFile("derived", "gaitkit_derived.mvnx")),
           _import("gaitlab.io.mvnx", "read_mvnx")),
    Reader("xsens", "text", _s("xsens_opensense", "MT_012005D6_009-001_00B421E6.txt",
                               "MT_012005D6_009-001_00B4227D.txt")
           + _s("xsens_ipol", "1-1_lb.txt", "2-1_rf.txt"), _import("gaitlab.io.xsens", "read_mtmanager")),
    Reader("leg2d", "text", _s("gaitanalysistoolkit", "leg2d_rawdata.txt"), _import("gaitlab.io.tables", "read_leg2d")),
    Reader("leg2d_reference", "text", _s("gaitanalysistoolkit", "leg2d_refresults_DERIVED.csv"),
           _import("gaitlab.io.tables", "read_leg2d_reference")),
    Reader("winter", "text", _s("bmc", "WinterTableA1.txt", "wn35b.txt"), _import("gaitlab.io.tables", "read_winter")),
    Reader("gaitmap_mocap", "text", _s("gaitmap", "mocap_sample.csv"),
           _import("gaitlab.io.tables", "read_gaitmap_mocap")),
    Reader("gaitmap_imu", "text", _s("gaitmap", "imu_sample_ms_left.csv", "imu_sample.csv"),
           _import("gaitlab.io.tables", "read_gaitmap_imu")),
    Reader("gaitmap_events", "text", _s("gaitmap", "stride_events_sample.csv", "stride_borders_sample.csv"),
           _import("gaitlab.io.tables", "read_gaitmap_events"), check_gaitmap_events),
    Reader("biomec", "text", _s("bmc", "BiomecII2018_gait_n.txt", "BiomecII2018_gait_d.txt"),
           _import("gaitlab.io.tables", "read_biomec")),
    Reader("bruijn", "text", _s("bruijn_gaitevents", "ExampleCoP.csv"),
           _import("gaitlab.io.tables", "read_bruijn_cop")),
    Reader("dflow", "text", _s("gaitanalysistoolkit", "example_vertical_grf.csv"),
           _import("gaitlab.io.tables", "read_vertical_grf")),
    Reader("gaitkit", "json", _s("gaitkit", "example_healthy.json"), _import("gaitlab.io.tables", "read_gaitkit_json")),
    Reader("pipeline", "toml", (SeedFile("derived", "pipeline_pig.toml", needs_data=True),
                                SeedFile("derived", "pipeline_trc.toml", needs_data=True),
                                SeedFile("repo", "pipelines/demo.toml", links=(("../data", "data"),)),
                                SeedFile("repo", "pipelines/reference.toml", needs_data=True,
                                         links=(("xsens_opensense.map", "pipelines/xsens_opensense.map"),))),
           _import("gaitlab.pipeline", "load")),
)}


@cache
def _seed_dir() -> Path:
    return Path(tempfile.mkdtemp(prefix="gaitlab-fuzz-seeds-"))


@cache
def seed_path(seed: SeedFile) -> Path | None:
    """Where the seed's unmutated bytes are (None when unavailable: dataset missing)."""
    if seed.source in ("fixture", "repo"):
        p = ROOT / "tests" / "fixtures" / seed.file if seed.source == "fixture" else ROOT / seed.file
        return p if p.is_file() else None
    if seed.source == "derived":
        return DERIVED[seed.file](_seed_dir())
    return _registry_path(seed.source, seed.file)


@cache
def seed_bytes(seed: SeedFile) -> bytes:
    p = seed_path(seed)
    assert p is not None
    return p.read_bytes()


def available_seeds(reader: str) -> list[SeedFile]:
    """The reader's seeds whose files (and companions) are present."""
    from gaitlab.datasets import data_dir

    out = []
    for s in READERS[reader].seeds:
        if s.needs_data and data_dir() is None:
            continue
        if seed_path(s) is not None and all(_registry_path(d, f) is not None for d, f in s.companions):
            out.append(s)
    return out


# ============================================================================ budgets
class Hang(BaseException):
    """Raised by SIGALRM when a case exceeds :data:`HARD_WALL_S` (BaseException: no reader swallows it)."""


def _status_kb(key: str) -> int:
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith(key + ":"):
                    return int(line.split()[1])
    except OSError:
        pass
    return 0


def _reset_peak_rss() -> bool:
    try:
        with open("/proc/self/clear_refs", "w", encoding="ascii") as fh:
            fh.write("5")
        return True
    except OSError:
        return False


@dataclass
class Measure:
    wall_s: float = 0.0
    cpu_s: float = 0.0
    peak_rss: int = 0  # bytes, this process during the case (or since start when VmHWM cannot be reset)
    child_peak_rss: int = 0  # bytes, the largest child process so far (ru_maxrss of RUSAGE_CHILDREN)


@contextmanager
def budget(hard_wall_s: float = HARD_WALL_S) -> Iterator[Measure]:
    """Run a block under the case budget; fills the yielded :class:`Measure` on exit.

    SIGALRM raises :class:`Hang` after ``hard_wall_s``; the soft address-space limit is set to the
    current size plus :data:`ADDRESS_SPACE_EXTRA` for the block and restored after it.
    """
    meas = Measure()
    old_handler = signal.getsignal(signal.SIGALRM)

    def on_alarm(signum: int, frame: Any) -> None:
        raise Hang(f"still running after {hard_wall_s:g} s")

    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    limit = _status_kb("VmSize") * 1024 + ADDRESS_SPACE_EXTRA
    if hard != resource.RLIM_INFINITY:
        limit = min(limit, hard)
    _reset_peak_rss()
    r0 = resource.getrusage(resource.RUSAGE_SELF)
    c0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, hard_wall_s)
    resource.setrlimit(resource.RLIMIT_AS, (limit, hard))
    try:
        yield meas
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))
        signal.signal(signal.SIGALRM, old_handler)
        meas.wall_s = time.perf_counter() - t0
        r1 = resource.getrusage(resource.RUSAGE_SELF)
        c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        meas.cpu_s = (r1.ru_utime + r1.ru_stime - r0.ru_utime - r0.ru_stime
                      + c1.ru_utime + c1.ru_stime - c0.ru_utime - c0.ru_stime)
        meas.peak_rss = _status_kb("VmHWM") * 1024 or r1.ru_maxrss * 1024
        meas.child_peak_rss = c1.ru_maxrss * 1024 if c1.ru_maxrss > c0.ru_maxrss else 0


# ============================================================================ one case
@dataclass
class CaseResult:
    seed: int
    reader: str
    case: int
    source: str
    mutations: list[str]
    outcome: str  # "read" | "error" | "FAILURE"
    detail: str = ""
    where: str = ""
    wall_s: float = 0.0
    cpu_s: float = 0.0
    peak_rss_mb: float = 0.0
    child_peak_rss_mb: float = 0.0
    traceback: str = field(default="", repr=False)

    @property
    def key(self) -> str:
        return f"--seed {self.seed} --reader {self.reader} --case {self.case}"


def _gaitlab_frame(tb: Any) -> str:
    frames = traceback.extract_tb(tb)
    mine = [f for f in frames if "/gaitlab/" in f.filename.replace("\\", "/")]
    f = (mine or frames or [None])[-1]
    if f is None:
        return ""
    rel = f.filename.split("/gaitlab/", 1)[-1] if "/gaitlab/" in f.filename else f.filename
    return f"gaitlab/{rel}:{f.lineno} in {f.name}"


def case_input(reader: str, case: int, seed: int = 0) -> tuple[SeedFile, bytes, list[str]]:
    """The seed file and mutated bytes of a case (deterministic for ``(seed, reader, case)``)."""
    rng = random.Random(f"gaitlab-fuzz:{seed}:{reader}:{case}")
    seeds = available_seeds(reader)
    if not seeds:
        raise LookupError(f"no seed file available for reader {reader} (GAITLAB_DATA set?)")
    s = rng.choice(seeds)
    data, done = mutate(rng, seed_bytes(s), READERS[reader].kind)
    return s, data, done


def run_case(reader: str, case: int, seed: int = 0, workdir: Path | None = None) -> CaseResult:
    """Mutate, write, read under the budget, and classify one case."""
    from gaitlab.errors import GaitlabError

    spec = READERS[reader]
    try:
        s, data, done = case_input(reader, case, seed)
    except Exception as exc:  # noqa: BLE001 - a bug of the harness: visible as a FAILURE, never a dead worker
        return CaseResult(seed, reader, case, "", [], "FAILURE", f"harness: {type(exc).__name__}: {exc}",
                          _gaitlab_frame(exc.__traceback__), traceback="".join(traceback.format_exception(exc)))
    base = Path(workdir) if workdir is not None else Path(tempfile.gettempdir())
    d = Path(tempfile.mkdtemp(prefix=f"{reader}-{case}-", dir=base))
    try:
        case_dir = d / "case"
        case_dir.mkdir()
        if s.source == "derived" and s.file.endswith(".toml"):  # the relative input of the derived pipelines
            (case_dir / "notes.txt").write_text("fuzz seed companion\n")
        for name, rel in s.links:
            if (ROOT / rel).exists():
                (case_dir / name).symlink_to(ROOT / rel)
        target = case_dir / Path(s.file).name
        target.write_bytes(data)
        comps = [p for p in (_registry_path(ds, f) for ds, f in s.companions) if p is not None]
        res = CaseResult(seed, reader, case, s.label, done, "FAILURE")
        obj = None
        try:
            with budget() as m, warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                obj = spec.call(target, comps)
                check_result(obj)
                if spec.check is not None:
                    spec.check(obj)
                casts = [str(w.message) for w in caught if "encountered in cast" in str(w.message)]
                if casts:  # NaN / inf / out-of-range floats turned into integers: undefined values returned
                    raise Garbage(f"{casts[0]} during the read (integer overflow / NaN cast)")
        except Hang as exc:
            res.detail = f"hang: {exc}"
            res.where = _gaitlab_frame(exc.__traceback__)
        except GaitlabError as exc:
            res.outcome = "error"
            res.detail = str(exc).replace(str(d), "<tmp>")[:300]
        except Garbage as exc:
            res.detail = f"garbage: {exc}"
        except BaseException as exc:  # noqa: BLE001 - anything else is what we are looking for
            if isinstance(exc, KeyboardInterrupt):
                raise
            res.detail = f"{type(exc).__name__}: {str(exc).splitlines()[0][:200] if str(exc) else ''}"
            res.detail = res.detail.replace(str(d), "<tmp>")
            res.where = _gaitlab_frame(exc.__traceback__)
            res.traceback = "".join(traceback.format_exception(exc)).replace(str(d), "<tmp>")
        else:
            res.outcome = "read"
        del obj
        res.wall_s, res.cpu_s = round(m.wall_s, 4), round(m.cpu_s, 4)
        res.peak_rss_mb = round(m.peak_rss / 2**20, 1)
        res.child_peak_rss_mb = round(m.child_peak_rss / 2**20, 1)
        if res.outcome != "FAILURE":
            if m.cpu_s > BUDGET_CPU_S:
                res.outcome, res.detail = "FAILURE", f"slow: {m.cpu_s:.2f} s CPU > {BUDGET_CPU_S} s ({res.detail})"
            elif max(m.peak_rss, m.child_peak_rss) > BUDGET_BYTES:
                res.outcome, res.detail = "FAILURE", f"memory: peak {max(m.peak_rss, m.child_peak_rss) >> 20} MB"
        return res
    finally:
        shutil.rmtree(d, ignore_errors=True)


# ============================================================================ battery
def plan(cases: int, reader: str | None = None, only_case: int | None = None) -> list[tuple[str, int]]:
    """The (reader, case) pairs of a run: case i goes to reader i mod R (all readers) or to ``reader``."""
    names = [reader] if reader else [n for n in READERS if available_seeds(n)]
    if only_case is not None:
        return [(names[0], only_case)]
    return [(names[i % len(names)], i) if not reader else (reader, i) for i in range(cases)]


def _worker(jobs: list[tuple[str, int]], seed: int, conn: Any, workdir: str) -> None:  # pragma: no cover - child
    try:
        for reader, case in jobs:
            conn.send(("start", reader, case))
            r = run_case(reader, case, seed, Path(workdir))
            conn.send(("done", asdict(r)))
    finally:
        conn.close()


def run_battery(jobs: list[tuple[str, int]], seed: int = 0, processes: int = 1,
                progress: Callable[[int, int], None] | None = None) -> list[CaseResult]:
    """Run every job; with ``processes > 1`` in forked workers watched by a watchdog (a worker silent for
    :data:`WATCHDOG_S` is killed and its current case counted as a hang)."""
    import multiprocessing as mp
    from multiprocessing.connection import wait

    workdir = tempfile.mkdtemp(prefix="gaitlab-fuzz-")
    for r in {r for r, _ in jobs}:  # build derived seeds once, before forking
        available_seeds(r)
    results: list[CaseResult] = []
    try:
        if processes <= 1:
            for i, (reader, case) in enumerate(jobs):
                results.append(run_case(reader, case, seed, Path(workdir)))
                if progress:
                    progress(i + 1, len(jobs))
            return results
        ctx = mp.get_context("fork")
        todo = [jobs[i::processes] for i in range(processes)]
        live: dict[Any, dict[str, Any]] = {}

        def start(chunk: list[tuple[str, int]]) -> None:
            if not chunk:
                return
            recv, send = ctx.Pipe(duplex=False)
            proc = ctx.Process(target=_worker, args=(chunk, seed, send, workdir))
            proc.start()
            send.close()
            live[recv] = {"proc": proc, "chunk": list(chunk), "current": None, "t": time.monotonic()}

        for chunk in todo:
            start(chunk)
        while live:
            ready = wait(list(live), timeout=1.0)
            for conn in ready:
                st = live[conn]
                try:
                    msg = conn.recv()
                except EOFError:
                    st["proc"].join()
                    if st["current"] is not None:  # the worker died inside a case
                        reader, case = st["current"]
                        results.append(CaseResult(seed, reader, case, "", [], "FAILURE",
                                                  f"worker died (exit {st['proc'].exitcode})"))
                        rest = st["chunk"][st["chunk"].index(st["current"]) + 1:]
                        del live[conn]
                        start(rest)
                    else:
                        del live[conn]
                    continue
                st["t"] = time.monotonic()
                if msg[0] == "start":
                    st["current"] = (msg[1], msg[2])
                else:
                    results.append(CaseResult(**msg[1]))
                    st["current"] = None
                    if progress:
                        progress(len(results), len(jobs))
            for conn, st in list(live.items()):
                if st["current"] is not None and time.monotonic() - st["t"] > WATCHDOG_S:
                    st["proc"].kill()
                    st["proc"].join()
                    reader, case = st["current"]
                    results.append(CaseResult(seed, reader, case, "", [], "FAILURE",
                                              f"hang: worker silent for {WATCHDOG_S:g} s, killed"))
                    rest = st["chunk"][st["chunk"].index(st["current"]) + 1:]
                    del live[conn]
                    conn.close()
                    start(rest)
        results.sort(key=lambda r: (r.reader, r.case))
        return results
    finally:
        shutil.rmtree(workdir, ignore_errors=True)


def summarise(results: list[CaseResult]) -> dict[str, Any]:
    """Counts per reader and outcome, budgets used, and failures grouped by signature."""
    per: dict[str, dict[str, Any]] = {}
    for r in results:
        d = per.setdefault(r.reader, {"cases": 0, "read": 0, "error": 0, "FAILURE": 0, "max_wall_s": 0.0,
                                      "max_cpu_s": 0.0, "max_rss_mb": 0.0, "max_child_rss_mb": 0.0,
                                      "wall_over_2s": 0})
        d["cases"] += 1
        d[r.outcome] += 1
        d["max_wall_s"] = max(d["max_wall_s"], r.wall_s)
        d["max_cpu_s"] = max(d["max_cpu_s"], r.cpu_s)
        d["max_rss_mb"] = max(d["max_rss_mb"], r.peak_rss_mb)
        d["max_child_rss_mb"] = max(d["max_child_rss_mb"], r.child_peak_rss_mb)
        d["wall_over_2s"] += r.wall_s > 2.0
    groups: dict[str, list[CaseResult]] = {}
    for r in results:
        if r.outcome == "FAILURE":
            sig = f"{r.reader} | {r.detail.split(':')[0]} | {r.where}"
            groups.setdefault(sig, []).append(r)
    total = {k: sum(d[k] for d in per.values()) for k in ("cases", "read", "error", "FAILURE", "wall_over_2s")}
    return {"per_reader": per, "total": total,
            "failures": {sig: [{"key": r.key, "source": r.source, "mutations": r.mutations, "detail": r.detail}
                               for r in rs] for sig, rs in sorted(groups.items())}}


def format_summary(s: dict[str, Any]) -> str:
    head = (f"{'reader':<16} {'cases':>6} {'read':>6} {'error':>6} {'FAILURE':>8} {'max wall s':>10} "
            f"{'max cpu s':>9} {'peak RSS MB':>11} {'child MB':>8}")
    out = [head, "-" * len(head)]
    for name, d in sorted(s["per_reader"].items()):
        out.append(f"{name:<16} {d['cases']:>6} {d['read']:>6} {d['error']:>6} {d['FAILURE']:>8} "
                   f"{d['max_wall_s']:>10.3f} {d['max_cpu_s']:>9.3f} {d['max_rss_mb']:>11.0f} "
                   f"{d['max_child_rss_mb']:>8.0f}")
    t = s["total"]
    out.append("-" * len(head))
    out.append(f"{'TOTAL':<16} {t['cases']:>6} {t['read']:>6} {t['error']:>6} {t['FAILURE']:>8}   "
               f"(cases over 2 s wall: {t['wall_over_2s']})")
    if s["failures"]:
        out.append("")
        out.append(f"FAILURES ({t['FAILURE']} cases, {len(s['failures'])} signatures):")
        for sig, rs in s["failures"].items():
            out.append(f"  [{len(rs)}] {sig}")
            for r in rs[:3]:
                what = "; ".join(r["mutations"])[:120]
                out.append(f"      {r['key']}  ({r['source']}: {what}) -> {r['detail'][:160]}")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tests.fuzz", description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", type=int, default=1000, help="number of cases (default 1000)")
    ap.add_argument("--seed", type=int, default=0, help="battery seed (default 0)")
    ap.add_argument("--reader", choices=sorted(READERS), default=None, help="fuzz only this reader")
    ap.add_argument("--case", type=int, default=None, help="run only this case number (needs --reader)")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="worker processes (default: CPUs)")
    ap.add_argument("--json", type=Path, default=None, help="write the summary and every case to this file")
    ap.add_argument("--show", action="store_true", help="print the mutations and traceback of each failure")
    a = ap.parse_args(argv)
    if a.case is not None and a.reader is None:
        ap.error("--case needs --reader")
    os.environ.setdefault("MPLBACKEND", "Agg")
    if not os.environ.get("GAITLAB_DATA") and (ROOT.parent / "shared" / "data").is_dir():
        os.environ["GAITLAB_DATA"] = str(ROOT.parent / "shared" / "data")
    jobs = plan(a.cases, a.reader, a.case)
    t0 = time.perf_counter()
    last = [0.0]

    def progress(done: int, total: int) -> None:
        if sys.stderr.isatty() and time.perf_counter() - last[0] > 1.0:
            last[0] = time.perf_counter()
            print(f"\r{done}/{total} cases", end="", file=sys.stderr, flush=True)

    results = run_battery(jobs, a.seed, 1 if len(jobs) < 8 else a.jobs, progress)
    if sys.stderr.isatty():
        print(file=sys.stderr)
    s = summarise(results)
    print(f"gaitlab fuzz: seed {a.seed}, {len(jobs)} cases, {a.jobs if len(jobs) >= 8 else 1} processes, "
          f"{time.perf_counter() - t0:.1f} s")
    print(format_summary(s))
    if a.show:
        for r in results:
            if r.outcome == "FAILURE" or a.case is not None:
                print(f"\n=== {r.key} [{r.outcome}] {r.source}: {'; '.join(r.mutations)}\n{r.detail}\n{r.traceback}")
    if a.json:
        a.json.write_text(json.dumps({"seed": a.seed, "summary": s, "cases": [asdict(r) for r in results]},
                                     indent=1, sort_keys=True))
    return 1 if s["total"]["FAILURE"] else 0


if __name__ == "__main__":
    sys.exit(main())
