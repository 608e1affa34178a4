"""One entry point for every recording: :func:`read_trial` picks the reader.

Dispatch (first match wins; ``format=`` overrides it):

========================  =================================================================
input                     reader
========================  =================================================================
directory with trial.json :meth:`gaitlab.trial.Trial.load`
``.c3d`` / C3D bytes      :func:`gaitlab.io.c3d.read_c3d`
``.trc`` + sibling        :func:`gaitlab.io.cortex.read_cortex` (Cortex / Motion Analysis)
``.forces``
``.trc``                  :func:`gaitlab.io.opensim.read_trc`
``.mvnx``                 :func:`gaitlab.io.mvnx.read_mvnx`
``.txt`` / ``.csv``       sniffed from the first lines: Xsens MT Manager (``//`` header or
                          ``Acquisition frequency``), leg2d raw data (``% TimeStamp``),
                          Winter tables (quoted ``'FRAME'`` header or ``wn..`` marker file),
                          gaitmap mocap CSV (two-row header ``,x,y,z``), BiomecII (``Time FHx``)
``.json``                 :func:`gaitlab.io.tables.read_gaitkit_json`
========================  =================================================================

The non-C3D readers live in their own modules (written alongside this one); each is
imported only when needed, and a missing module becomes a clean
:class:`~gaitlab.errors.InputError` rather than an ImportError.
"""

from __future__ import annotations

import importlib
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

from gaitlab.errors import InputError

#: format name -> (module, function, description)
READERS: dict[str, tuple[str, str, str]] = {
    "trial": ("gaitlab.trial", "Trial.load", "gaitlab trial directory (trial.json + .npz tables)"),
    "c3d": ("gaitlab.io.c3d", "read_c3d", "C3D (markers, analogs, force plates, events, Plug-in Gait)"),
    "trc": ("gaitlab.io.opensim", "read_trc", "OpenSim / generic TRC marker file"),
    "cortex": ("gaitlab.io.cortex", "read_cortex", "Cortex TRC + .forces"),
    "mvnx": ("gaitlab.io.mvnx", "read_mvnx", "Xsens MVN XML export"),
    "xsens": ("gaitlab.io.xsens", "read_mtmanager", "Xsens MT Manager text export"),
    "leg2d": ("gaitlab.io.tables", "read_leg2d", "leg2d raw data (van den Bogert, GaitAnalysisToolKit)"),
    "winter": ("gaitlab.io.tables", "read_winter", "Winter marker tables (WinterTableA1, wn35b)"),
    "gaitmap_mocap": ("gaitlab.io.tables", "read_gaitmap_mocap", "gaitmap mocap CSV (two-row header)"),
    "biomec": ("gaitlab.io.tables", "read_biomec", "BiomecII2018 shank/foot + force plate text"),
    "gaitkit": ("gaitlab.io.tables", "read_gaitkit_json", "gaitkit example JSON (Fukuchi 2018 angles + landmarks)"),
}

SNIFF_BYTES = 4096


def formats() -> dict[str, str]:
    """Supported format names and what they read."""
    return {k: v[2] for k, v in READERS.items()}


def _supported() -> str:
    return ", ".join(f"{k} ({v[2]})" for k, v in READERS.items())


def is_c3d_bytes(head: bytes) -> bool:
    """True when ``head`` (the first bytes of a file) looks like a C3D header.

    Parameters
    ----------
    head
        At least the first two bytes (parameter block pointer, then 0x50).
    """
    return len(head) >= 2 and head[1] == 0x50 and 2 <= head[0] <= 64


def sniff_format(path: str | os.PathLike) -> str:
    """Format name of ``path`` from its extension and first bytes.

    Parameters
    ----------
    path
        A recording or a gaitlab trial folder.

    Raises
    ------
    InputError
        Missing path or unrecognised content; the message lists the supported formats.
    """
    p = Path(path)
    if p.is_dir():
        if (p / "trial.json").is_file():
            return "trial"
        raise InputError(p, f"directory without trial.json; expected a recording file or a gaitlab trial "
                         f"directory. Supported: {_supported()}")
    if not p.exists():
        raise InputError(p, "no such file; expected an existing recording")
    ext = p.suffix.lower()
    try:
        with open(p, "rb") as fh:
            head = fh.read(SNIFF_BYTES)
    except OSError as exc:
        raise InputError(p, f"cannot read file ({exc.strerror})") from None
    if ext == ".c3d":
        return "c3d"
    if ext == ".trc":
        return "cortex" if p.with_suffix(".forces").is_file() else "trc"
    if ext == ".mvnx":
        return "mvnx"
    if ext == ".json" and head.lstrip()[:1] == b"{":
        return "gaitkit"
    if ext in (".txt", ".csv", ".tsv", ".dat", ""):
        fmt = _sniff_text(head)
        if fmt:
            return fmt
    if is_c3d_bytes(head):
        return "c3d"
    if not head:
        raise InputError(p, f"file is empty; expected a recording. Supported: {_supported()}")
    raise InputError(p, f"unrecognised format (extension '{ext or 'none'}'); expected one of: {_supported()}")


def _sniff_text(head: bytes) -> str | None:
    try:
        text = head.decode("utf-8")
    except UnicodeDecodeError:
        try:
            text = head.decode("latin-1")
        except UnicodeDecodeError:  # pragma: no cover - latin-1 decodes anything
            return None
    lines = [ln.strip() for ln in text.splitlines()[:4]]
    if not lines:
        return None
    first = lines[0]
    second = lines[1] if len(lines) > 1 else ""
    if first.startswith("//") or first.lower().startswith("acquisition frequency"):
        return "xsens"
    if first.startswith("%") and ("TimeStamp" in first or ".PosX" in first):
        return "leg2d"
    if first.startswith("'FRAME'") or (first.lower().startswith("wn") and second.startswith("Time")):
        return "winter"
    if first.startswith(",") and second.replace(" ", "").startswith(",x,y,z"):
        return "gaitmap_mocap"
    if first.startswith("Time") and "\t" in first and "FHx" in first:
        return "biomec"
    if first.startswith("<?xml") and "mvnx" in text[:1000].lower():
        return "mvnx"
    return None


def _resolve(fmt: str, path: Path) -> Callable[..., Any]:
    module, attr, desc = READERS[fmt]
    try:
        mod = importlib.import_module(module)
    except ImportError as exc:
        raise InputError(path, f"reader for {desc} not available in this installation ({exc}); "
                         f"expected module {module}", field="format") from None
    obj: Any = mod
    try:
        for part in attr.split("."):
            obj = getattr(obj, part)
    except AttributeError:
        raise InputError(path, f"reader for {desc} not available ({module}.{attr} missing)", field="format") from None
    return obj


def read_trial(path: str | os.PathLike, *, format: str | None = None, **options: Any) -> Any:  # noqa: A002
    """Read any supported recording into a :class:`~gaitlab.trial.Trial`.

    Parameters
    ----------
    path
        Recording file, or a gaitlab trial directory.
    format
        Force a reader (a key of :data:`READERS`); default: sniffed from the extension and
        the first bytes (:func:`sniff_format`).
    **options
        Passed to the reader (e.g. ``fz_threshold`` for C3D).

    Returns
    -------
    Trial
        In SI units and the gaitlab lab frame (X progression, Y left, Z up).

    Raises
    ------
    InputError
        Unknown format (the message lists the supported ones), missing reader module,
        or whatever the reader refuses.
    """
    p = Path(path)
    if format is not None:
        fmt = format.strip().lower()
        if fmt not in READERS:
            raise InputError(p, f"unknown format '{format}'; expected one of: {', '.join(READERS)}", field="format")
        if not p.exists():
            raise InputError(p, "no such file; expected an existing recording")
    else:
        fmt = sniff_format(p)
    reader = _resolve(fmt, p)
    if fmt == "cortex":
        forces = options.pop("forces_path", None) or p.with_suffix(".forces")
        trial = reader(p, forces if Path(forces).is_file() else None, **options)
    else:
        try:
            trial = reader(p, **options)
        except TypeError as exc:
            if "unexpected keyword" in str(exc):
                raise InputError(p, f"option not understood by the {fmt} reader ({exc})", field="options") from None
            raise
    prov = getattr(trial, "provenance", None)
    if isinstance(prov, dict):
        prov.setdefault("format", fmt)
    return trial


def info_dict(path: str, fmt: str | None = None) -> dict[str, Any]:
    """The ``gaitlab info --json`` object for ``path`` (the CLI and :mod:`gaitlab.corpus` both use it).

    Parameters
    ----------
    path
        A recording (any format :func:`read_trial` reads).
    fmt
        Force a reader (a key of :data:`READERS`); sniffed when None.
    """
    obj = read_trial(path, format=fmt)
    if hasattr(obj, "summary"):
        out = obj.summary()
        out["notes"] = obj.provenance.get("notes", [])
        return out
    # readers returning a table (IMU exports): shape and columns only
    cols = [str(c) for c in getattr(obj, "columns", [])]
    return {"format": fmt or sniff_format(path), "source": str(path), "rows": int(len(obj)), "columns": cols}
