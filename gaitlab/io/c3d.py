"""C3D reader and writer (ezc3d), hardened against corrupt files.

Reading happens in three steps:

1. :func:`gaitlab.io.c3d_guard.inspect_c3d` validates the raw header and every
   parameter record in pure Python and refuses a file whose size cannot hold the data it
   declares (ezc3d would silently truncate it).
2. ezc3d reads the file in a **child process** under an address-space limit
   (:data:`CHILD_MEMORY_BYTES` above the child's starting size) and a timeout, so a file
   that still fools ezc3d costs bounded time and memory.
3. The raw arrays are converted to a :class:`~gaitlab.trial.Trial`: SI units, the
   gaitlab lab frame (X progression, Y left, Z up), force *on the body*, COP masked where
   the plate is unloaded, unloaded-plate baselines removed, events re-based to the
   file's first frame, Plug-in Gait outputs separated from markers.

Conventions measured on the real files in ``GAITLAB_DATA`` (ezc3d 1.7.2):

* ``extract_forceplat_data=True`` returns, in the file's lab frame, a force whose vertical
  component is positive during stance and whose horizontal component opposes
  progression in early stance (braking) in all seven C3D files: it is already the force
  applied *to the body*.  The moment is about the plate centre (mean of the corners),
  N·mm, consistent with that force (COP = centre + (-My/Fz, Mx/Fz) reproduces ezc3d's COP
  to < 0.2 mm).  The reader still checks the vertical sign on every file and flips it
  (with a note) if a plate reads negative when loaded.
* COP and free moment are recomputed here from the (baseline-corrected) force and moment
  so that the baseline correction reaches them.
"""

from __future__ import annotations

import contextlib
import fcntl
import math
import os
import re
import resource
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from gaitlab.errors import InputError
from gaitlab.events import CONTACT_THRESHOLD_N, SIGN_CHECK_FZ_N
from gaitlab.io.c3d_guard import C3DLayout, inspect_c3d
from gaitlab.io.forceplates import PlatformError, platform_wrenches
from gaitlab.io.reltech import uwa_landmarks
from gaitlab.trial import Event, ForcePlate, Subject, Trial, make_provenance, progression_rotation

#: Extra address space allowed to the ezc3d child process beyond its size at fork (bytes).
CHILD_MEMORY_BYTES = 1 << 30
#: Base time allowed to the ezc3d child (s); plus :data:`CHILD_SECONDS_PER_MB` per MB of file.
CHILD_TIMEOUT_S = 2.0
CHILD_SECONDS_PER_MB = 0.5
#: Wall-clock limit = max(CHILD_WALL_FACTOR x the CPU budget, CHILD_WALL_FLOOR_S): it only catches a
#: child that hangs without computing; the 2 s budget itself is CPU time (robust on a loaded machine).
CHILD_WALL_FACTOR = 5.0
CHILD_WALL_FLOOR_S = 10.0
#: Pipe buffer asked for the child's payload (bytes; Linux caps it at /proc/sys/fs/pipe-max-size, 1 MB by default).
PIPE_BYTES = 1 << 20
#: Largest plausible marker coordinate after unit conversion (m); beyond it the data block is corrupt.
MAX_COORDINATE_M = 100.0
#: Largest plausible analog value in file units after ezc3d scaling (a 16-bit ADC times any sane scale).
MAX_ANALOG_VALUE = 1e9
#: Unloaded-plate baseline detection: window length (s), max std of Fz in a quiet window (N),
#: max |Fz| an unloaded plate may read (N), min total quiet duration (s).
BASELINE_WINDOW_S = 0.05
BASELINE_QUIET_STD_N = 3.0
BASELINE_MAX_FZ_N = 60.0
BASELINE_MIN_QUIET_S = 0.1

POINT_UNITS = {"mm": 1e-3, "cm": 1e-2, "dm": 0.1, "m": 1.0, "in": 0.0254, "inch": 0.0254, "ft": 0.3048}
PIG_GROUPS = ("ANGLES", "FORCES", "MOMENTS", "POWERS", "SCALARS")
_PIG_SUFFIX = re.compile(r"(Angles?|Moment|Power|Force|GRF|CentreOfMass\w*|COM\w*)V?$")
#: Plug-in Gait virtual segment points: <side><segment><O|A|L|P> (origin and axis ends).
_VIRTUAL = re.compile(r"^[LR]?(PEL|FE|TI|FO|TO|HU|RA|HN|HED|HE|TRX|CSP|SKU)[OAPL]$")
_UNLABELLED = re.compile(r"^\*\d+$")


# ============================================================================ child read
def _limit_memory(extra: int) -> None:
    """Cap this process's address space at its current size plus ``extra`` bytes."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            vm = next(int(line.split()[1]) * 1024 for line in fh if line.startswith("VmSize:"))
    except (OSError, StopIteration, ValueError):
        vm = 0
    limit = vm + extra
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    if hard != resource.RLIM_INFINITY:
        limit = min(limit, hard)
    resource.setrlimit(resource.RLIMIT_AS, (limit, hard))


def _vectors(seq: Any) -> np.ndarray:
    """(3, n) array from ezc3d's per-frame ``Vector3d`` sequence (fallback path only)."""
    if not len(seq):
        return np.zeros((3, 0))
    return np.array([v.to_array()[:, 0] for v in seq]).T


def _ezc3d_payload(path: str, extract_plates: bool, keep: list | None = None) -> dict[str, Any]:
    """Read with ezc3d and copy what gaitlab needs into plain numpy / python objects.

    Force platforms (types 1 to 4) are computed from the analog array and the FORCE_PLATFORM
    parameters by :func:`gaitlab.io.forceplates.platform_wrenches`, which reproduces ezc3d's C++
    ``ForcePlatforms`` module (equal to the last bit on the real files) a channel at a time.  Any
    other platform type, or parameters on which ezc3d's result is undefined, goes through
    ezc3d's own module as before.  ``keep``: a list the ezc3d object is appended to, so that it is not
    freed on return (the child process exits without running its destructor, which frees every frame
    object one by one).
    """
    import ezc3d

    # ezc3d.c3d(path) minus what gaitlab does not read (camera masks, rotations): the same SWIG calls
    swig = ezc3d.ezc3d.c3d(path, ezc3d.ezc3d.Options(keepParametersTrailingSpaces=False, ignoreBadFormatting=False))
    if keep is not None:
        keep.append(swig)
    hdr = swig.header()
    n_sub = hdr.nbAnalogByFrame()
    header = {"points": {"size": hdr.nb3dPoints(), "frame_rate": hdr.frameRate(), "first_frame": hdr.firstFrame(),
                         "last_frame": hdr.lastFrame()},
              "analogs": {"size": hdr.nbAnalogs(), "frame_rate": n_sub * hdr.frameRate(),
                          "first_frame": n_sub * hdr.firstFrame(), "last_frame": n_sub * (hdr.lastFrame() + 1) - 1}}
    params: dict[str, dict[str, Any]] = {}
    for g, grp in ezc3d.c3d.Parameters(swig.parameters()).items():
        if g == "__METADATA__":
            continue
        params[g] = {}
        for n, par in grp.items():
            if n == "__METADATA__":
                continue
            v = par["value"]
            params[g][n] = np.array(v) if isinstance(v, np.ndarray) else list(v) if isinstance(v, list) else v
    analogs = np.asarray(swig.get_analogs(), dtype=float)  # a new float64 array from SWIG: no copy
    wrapped = unwrap_int16_plate_channels(params, analogs)
    plates_error = None
    plates: list[dict[str, Any]] = []
    if extract_plates:
        keys = ("force", "moment", "corners", "origin", "unit_force", "unit_moment", "unit_position")
        try:
            wrenches = platform_wrenches(params, analogs)
        except PlatformError as exc:
            wrenches, plates_error = [], str(exc)
        except (TypeError, IndexError, KeyError):  # a parameter layout the numpy path did not foresee: ezc3d decides
            wrenches = None
        if wrenches is not None:
            plates = [{k: w[k] for k in keys} for w in wrenches]
        else:
            # ezc3d's C++ ForcePlatforms module, converted here a frame at a time
            try:
                for pf in ezc3d.ezc3d.ForcePlatforms(swig).forcePlatforms():
                    plates.append({
                        "force": _vectors(pf.forces()), "moment": _vectors(pf.moments()),
                        "corners": np.column_stack([v.to_array()[:, 0] for v in pf.corners()]),
                        "origin": pf.origin().to_array()[:, 0].copy(),
                        "unit_force": pf.forceUnit(), "unit_moment": pf.momentUnit(),
                        "unit_position": pf.positionUnit()})
            except (RuntimeError, ValueError, IndexError) as exc:
                plates, plates_error = [], str(exc)
    return {
        "header": header,
        "parameters": params,
        "points": np.asarray(swig.get_points(), dtype=float),
        "residuals": np.asarray(swig.get_point_residuals(), dtype=float),
        "analogs": analogs,
        "platforms": plates,
        "plates_error": plates_error,
        "analogs_unwrapped": wrapped,
    }


def unwrap_int16_plate_channels(params: dict[str, dict[str, Any]], analogs: np.ndarray) -> list[str]:
    """Undo 16-bit wrap-around in the force-platform analog channels, in place; the labels of those fixed.

    Some exports store a plate channel beyond the 16-bit range (e.g. Mx in N·mm above 32.767 N·m): the
    stored counts jump by 65536 between two samples (measured on corpus/moissenet__walkNorm_NP1001a16.c3d:
    Moment.Mx1 31639 -> -32455 at 1500 Hz, a 254 mm jump of the centre of pressure in mid-stance).  A real
    step of more than half the 16-bit range between consecutive samples is not physical, so such steps are
    taken as wraps and unwrapped (period 65536 counts, ANALOG SCALE / GEN_SCALE / OFFSET applied).

    Parameters
    ----------
    params
        The file's parameters (group -> name -> value), for ANALOG and FORCE_PLATFORM.
    analogs
        (1, channels, samples) analog data in the file's units, modified in place.
    """
    an, fp = params.get("ANALOG", {}), params.get("FORCE_PLATFORM", {})
    if analogs.ndim != 3 or not analogs.shape[2] or "CHANNEL" not in fp:
        return []
    try:
        rows = sorted({int(r) - 1 for r in np.asarray(fp["CHANNEL"]).ravel()})
        scale = np.asarray(an.get("SCALE", []), dtype=float).ravel()
        offset = np.asarray(an.get("OFFSET", []), dtype=float).ravel()
        gen = float(np.asarray(an.get("GEN_SCALE", [1.0]), dtype=float).ravel()[0])
    except (TypeError, ValueError, IndexError):
        return []
    labels = list(an.get("LABELS", []))
    fixed = []
    for r in rows:
        if not (0 <= r < analogs.shape[1] and r < scale.size) or scale[r] == 0 or gen == 0:
            continue
        k = scale[r] * gen
        counts = analogs[0, r] / k + (offset[r] if r < offset.size else 0.0)
        if not np.all(np.isfinite(counts)) or np.abs(counts).max() > 32768 or \
                not np.any(np.abs(np.diff(counts)) > 32768):
            continue
        counts = np.unwrap(counts, period=65536.0)
        analogs[0, r] = (counts - (offset[r] if r < offset.size else 0.0)) * k
        fixed.append(str(labels[r]).strip() if r < len(labels) else f"channel {r + 1}")
    return fixed


#: dtype kinds a payload array may have (no object or void arrays: nothing but numbers and text).
_PAYLOAD_KINDS = frozenset("biufcSU")


def encode_payload(obj: Any) -> bytearray:
    """Serialise a reader payload without pickle: JSON for the structure, raw buffers for the arrays.

    Layout: 8-byte little-endian length of the JSON text, the JSON text, then the arrays' bytes, each
    starting at a multiple of 8 bytes from the end of the text (native byte order; the JSON names each
    array's dtype, shape, offset and memory order, C or Fortran).  Object arrays become lists.  (An ``.npz`` archive
    was a copy and a CRC per array: 15 % of a read.)
    """
    import json

    arrays: list[np.ndarray] = []

    def walk(x: Any) -> Any:
        if isinstance(x, np.ndarray):
            if x.dtype == object:
                return walk(x.tolist())
            arrays.append(x)
            return {"__nd__": len(arrays) - 1}
        if isinstance(x, dict):
            return {"__dict__": [[walk(k), walk(v)] for k, v in x.items()]}
        if isinstance(x, list | tuple):
            return [walk(v) for v in x]
        if isinstance(x, np.generic):
            return x.item()
        if isinstance(x, bytes):
            return {"__bytes__": x.decode("latin-1")}
        if isinstance(x, float) and not np.isfinite(x):
            return {"__float__": repr(x)}
        return x

    tree = walk(obj)
    specs: list[tuple[str, list[int], int, str]] = []
    offsets: list[int] = []
    offset = 0
    for k, arr in enumerate(arrays):
        # the memory layout is kept (Fortran-ordered parameters stay so: reductions round by layout)
        order = "F" if arr.ndim > 1 and arr.flags.f_contiguous and not arr.flags.c_contiguous else "C"
        arrays[k] = arr = arr.T if order == "F" else arr if arr.flags.c_contiguous else arr.copy(order="C")
        specs.append((arr.dtype.str, list(arr.shape), offset, order))
        offsets.append(offset)
        offset += -(-arr.nbytes // 8) * 8
    text = json.dumps({"tree": tree, "arrays": specs}, allow_nan=False).encode()
    out = bytearray(8 + len(text) + offset)
    out[:8] = len(text).to_bytes(8, "little")
    out[8:8 + len(text)] = text
    base = 8 + len(text)
    for arr, off in zip(arrays, offsets, strict=True):
        if arr.nbytes:
            np.frombuffer(out, dtype=np.uint8, count=arr.nbytes, offset=base + off)[:] = arr.reshape(-1).view(np.uint8)
    return out


def decode_payload(data: bytes | bytearray) -> Any:
    """Inverse of :func:`encode_payload` (no code can run from the bytes); arrays view ``data`` (writable
    when ``data`` is a bytearray)."""
    import json

    n = int.from_bytes(data[:8], "little")
    head = json.loads(bytes(data[8:8 + n]).decode())
    base = 8 + n
    arrays = []
    for dtype_str, shape, off, order in head["arrays"]:
        dt = np.dtype(dtype_str)
        if dt.kind not in _PAYLOAD_KINDS or not all(isinstance(d, int) and d >= 0 for d in shape):
            raise ValueError(f"payload array of dtype {dtype_str} / shape {shape}; expected numbers or text")
        count = math.prod(shape)
        if not isinstance(off, int) or off < 0 or base + off + count * dt.itemsize > len(data):
            raise ValueError("payload shorter than its arrays")
        arr = (np.frombuffer(data, dtype=dt, count=count, offset=base + off).reshape(tuple(shape)) if count
               else np.zeros(tuple(shape), dtype=dt))
        arrays.append(arr.T if order == "F" else arr)

    def walk(x: Any) -> Any:
        if isinstance(x, dict):
            if "__nd__" in x:
                return arrays[x["__nd__"]]
            if "__dict__" in x:
                return {walk(k): walk(v) for k, v in x["__dict__"]}
            if "__bytes__" in x:
                return x["__bytes__"].encode("latin-1")
            if "__float__" in x:
                return float(x["__float__"])
        if isinstance(x, list):
            return [walk(v) for v in x]
        return x

    return walk(head["tree"])


def _limit_cpu(seconds: float) -> None:
    """Cap this process's CPU time (SIGXCPU beyond it): the budget is work done, not wall time on a busy machine."""
    soft, hard = resource.getrlimit(resource.RLIMIT_CPU)
    used = resource.getrusage(resource.RUSAGE_SELF)
    limit = int(used.ru_utime + used.ru_stime + seconds) + 1
    if hard != resource.RLIM_INFINITY:
        limit = min(limit, hard)
    resource.setrlimit(resource.RLIMIT_CPU, (limit, hard))


def _child(path: str, extract_plates: bool, wfd: int, extra: int,
           cpu_seconds: float = CHILD_TIMEOUT_S) -> None:  # pragma: no cover - runs in the child
    """Body of the forked reader: limit memory, read, send the encoded payload through ``wfd``, never return."""
    code = 0
    try:
        try:
            _limit_memory(extra)
            _limit_cpu(cpu_seconds)
            keep: list = []  # never freed: os._exit below skips ezc3d's destructor
            msg: tuple = ("ok", _ezc3d_payload(path, extract_plates, keep))
        except MemoryError:
            msg = ("error", "memory", f"ezc3d needed more than {extra >> 20} MB")
        except BaseException as exc:  # noqa: BLE001 - everything goes back to the parent as text
            msg = ("error", type(exc).__name__, str(exc))
        try:
            data = encode_payload(msg)
        except BaseException as exc:  # noqa: BLE001
            data = encode_payload(("error", type(exc).__name__, f"cannot encode the payload: {exc}"))
        view = memoryview(data)
        while view:
            view = view[os.write(wfd, view):]
    except BaseException:  # noqa: BLE001
        code = 1
    finally:
        os._exit(code)


def read_raw(path: str | os.PathLike, *, extract_plates: bool = True, isolate: bool = True,
             layout: C3DLayout | None = None) -> dict[str, Any]:
    """Validate a C3D file, then read it with ezc3d in a memory- and time-limited child.

    Parameters
    ----------
    path
        ``.c3d`` file.
    extract_plates
        Run ezc3d's force-platform extraction (types 1 to 4).
    isolate
        Read in a child process (default).  ``False`` reads in this process (after the
        same structural validation) — only for benchmarks.

    Returns
    -------
    dict with ``header``, ``parameters`` (group -> name -> value), ``points`` (4, n_points,
    n_frames) in file units, ``residuals`` (1, n_points, n_frames), ``analogs``
    (1, n_channels, n_samples) in file units, ``platforms`` (ezc3d dicts in N, N·mm, mm,
    file lab frame), ``plates_error`` and ``layout`` (:class:`C3DLayout`).
    """
    p = Path(path)
    layout = layout or inspect_c3d(p)
    if not isolate:
        payload = _ezc3d_payload(str(p), extract_plates)
    else:
        payload = _read_isolated(p, extract_plates)
    payload["layout"] = layout
    got = payload["points"].shape[2] if payload["points"].ndim == 3 else 0
    if layout.header_points and got != layout.frames:
        raise InputError(p, f"ezc3d read {got} frames but the file declares {layout.frames}; "
                         "expected every declared frame (corrupt data block?)", field="data")
    return payload


def _read_isolated(p: Path, extract_plates: bool) -> dict[str, Any]:
    """Fork a child that reads ``p`` with ezc3d under RLIMIT_AS and a timeout; return its payload.

    ``os.fork`` is used directly (not ``multiprocessing``) so that reading also works inside
    daemonic worker processes (e.g. Dask workers), which multiprocessing forbids to have children.
    """
    import select
    import signal
    import warnings

    import ezc3d  # noqa: F401 - imported before the fork: the child inherits it (6-8 ms per read otherwise)

    cpu_budget = CHILD_TIMEOUT_S + CHILD_SECONDS_PER_MB * p.stat().st_size / 1e6
    # The budget is CPU time (RLIMIT_CPU in the child); the wall-clock limit only catches a child
    # that hangs without computing, with room for a loaded machine.
    timeout = max(CHILD_WALL_FACTOR * cpu_budget, CHILD_WALL_FLOOR_S)
    rfd, wfd = os.pipe()
    with contextlib.suppress(OSError, AttributeError):  # Linux: a 1 MB pipe, ~16x fewer switches to pass the payload
        fcntl.fcntl(wfd, fcntl.F_SETPIPE_SZ, PIPE_BYTES)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # fork with threads: the child only reads one file
        pid = os.fork()
    if pid == 0:  # pragma: no cover - child
        os.close(rfd)
        _child(str(p), extract_plates, wfd, CHILD_MEMORY_BYTES, cpu_budget)
    os.close(wfd)
    chunks: list[bytes] = []
    deadline = time.monotonic() + timeout
    timed_out = False
    try:
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                timed_out = True
                break
            ready, _, _ = select.select([rfd], [], [], left)
            if not ready:
                timed_out = True
                break
            block = os.read(rfd, 1 << 20)
            if not block:
                break
            chunks.append(block)
    finally:
        os.close(rfd)
        if timed_out:
            os.kill(pid, signal.SIGKILL)
        _, status = os.waitpid(pid, 0)
    if timed_out:
        raise InputError(p, f"ezc3d did not finish within {timeout:.1f} s; expected a readable C3D "
                         "(corrupt file?)", field="data")
    if not chunks:
        code = os.waitstatus_to_exitcode(status)
        if code == -signal.SIGXCPU:
            raise InputError(p, f"ezc3d used more than {cpu_budget:.1f} s of CPU; expected a readable C3D "
                             "(corrupt file?)", field="data")
        raise InputError(p, f"ezc3d crashed while reading (exit code {code}); expected a readable C3D "
                         "(corrupt file?)", field="data")
    try:
        status_, *rest = decode_payload(bytearray().join(chunks))
    except (ValueError, KeyError, OSError, UnicodeDecodeError) as exc:
        raise InputError(p, f"the reader process returned an unreadable payload ({exc}); expected a "
                         "readable C3D", field="data") from None
    if status_ != "ok":
        kind, msg = rest
        if kind == "memory":
            raise InputError(p, f"reading needs more than {CHILD_MEMORY_BYTES >> 20} MB; expected a sane "
                             "C3D (corrupt declared sizes?)", field="data")
        raise InputError(p, f"ezc3d cannot read the file ({kind}: {msg}); expected a valid C3D", field="data")
    return rest[0]


# ============================================================================ pure helpers
def _param(params: dict, group: str, name: str, default: Any = None) -> Any:
    v = params.get(group, {}).get(name)
    return default if v is None else v


def _first(params: dict, group: str, name: str, default: Any = None) -> Any:
    v = _param(params, group, name)
    if v is None:
        return default
    if isinstance(v, str):
        return v
    arr = np.asarray(v).ravel()
    return arr[0].item() if arr.size else default


def _labels(params: dict, group: str, key: str, n: int | None) -> list[str]:
    """LABELS, LABELS2, ... concatenated and cut (or padded) to ``n`` entries (all when ``None``)."""
    out: list[str] = []
    k = 1
    while True:
        name = key if k == 1 else f"{key}{k}"
        v = _param(params, group, name)
        if v is None:
            break
        out.extend(str(s).strip() for s in (v if isinstance(v, list) else [v]))
        k += 1
    if n is None:
        return out
    return out[:n] + [""] * max(0, n - len(out))


def _unique(names: Sequence[str], prefix: str, notes: list[str], what: str) -> list[str]:
    seen: dict[str, int] = {}
    out = []
    for i, nm in enumerate(names):
        nm = nm or f"{prefix}{i + 1}"
        if nm in seen:
            seen[nm] += 1
            new = f"{nm}_{seen[nm]}"
            notes.append(f"duplicate {what} label '{nm}' (index {i}) renamed '{new}'")
            nm = new
        else:
            seen[nm] = 1
        out.append(nm)
    return out


def rotation_to_z_up(up_axis: int, up_sign: float) -> np.ndarray:
    """Proper rotation taking the file's vertical axis (``up_sign`` * e_axis) to +Z.

    Returns
    -------
    (3, 3) ``R`` with ``x_new = R @ x``; identity for a Z-up file.
    """
    if up_axis == 2 and up_sign > 0:
        return np.eye(3)
    up = np.zeros(3)
    up[up_axis] = np.sign(up_sign)
    # keep the horizontal axis that is "most X" as X (progression is fixed later)
    fwd = np.zeros(3)
    fwd[0 if up_axis != 0 else 1] = 1.0
    left = np.cross(up, fwd)
    return np.vstack([fwd, left, up])


def detect_vertical(corners: Sequence[np.ndarray], marker_xyz: np.ndarray) -> tuple[int, float, str]:
    """The file's vertical axis and its upward sign.

    Parameters
    ----------
    corners
        Force-plate corners, each (3, 4) in the file frame (any length unit).
    marker_xyz
        (n_markers, 3, n_frames) marker positions in the file frame (NaN allowed), same unit.

    Returns
    -------
    axis, sign, method
        Index of the vertical axis (0, 1, 2), +1 or -1 for up, and how it was found.
        With plates: the plate normal, up towards the markers.  Without: the axis along
        which markers spread most at any instant (the body is taller than it is wide or
        long), up where the median marker lies relative to the lowest one.
    """
    normals = []
    for c in corners:
        c = np.asarray(c, dtype=float)
        if c.shape != (3, 4) or not np.all(np.isfinite(c)):
            continue
        nrm = np.cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 1])
        if np.linalg.norm(nrm) > 0:
            normals.append(np.abs(nrm) / np.linalg.norm(nrm))
    m = np.asarray(marker_xyz, dtype=float)
    finite = np.isfinite(m).all(axis=1)
    if normals:
        axis = int(np.argmax(np.mean(normals, axis=0)))
        method = "force-plate normal"
    else:
        if not finite.any():
            return 2, 1.0, "default (no plates, no markers)"
        with np.errstate(invalid="ignore"):
            import warnings

            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                spread = np.nanmedian(np.nanmax(m, axis=0) - np.nanmin(m, axis=0), axis=1)
        axis = int(np.nanargmax(spread))
        method = "largest instantaneous marker spread"
    vals = m[:, axis, :][finite]
    if vals.size == 0:
        return axis, 1.0, method
    floor = np.mean([np.mean(c[axis]) for c in corners if np.asarray(c).shape == (3, 4)]) if normals \
        else np.nanmin(vals)
    sign = 1.0 if np.nanmedian(vals) - floor >= 0 else -1.0
    return axis, sign, method


def is_virtual_point(name: str, labels: set[str]) -> bool:
    """Plug-in Gait virtual segment point: ``<side><segment><O|A|L|P>`` with all four siblings present."""
    if not _VIRTUAL.match(name):
        return False
    stem = name[:-1]
    return all(stem + s in labels for s in "OAPL")


PELVIS_MARKERS = ("LASI", "RASI", "LPSI", "RPSI", "SACR", "VSAC", "L_IAS", "R_IAS", "L_IPS", "R_IPS",
                  "LASIS", "RASIS", "PV1", "PV2", "PV3")


def trunk_trajectory(markers: dict[str, np.ndarray]) -> np.ndarray:
    """Mean of the pelvis markers present (else the median of all markers), (n, 3), same frame."""
    lut = {k.upper(): v for k, v in markers.items()}
    chosen = [lut[k] for k in PELVIS_MARKERS if k in lut]
    stack = np.stack(chosen or list(markers.values()))
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.nanmean(stack, axis=0) if chosen else np.nanmedian(stack, axis=0)


def unloaded_baseline(force: np.ndarray, moment: np.ndarray, rate: float, *,
                      window_s: float = BASELINE_WINDOW_S, quiet_std: float = BASELINE_QUIET_STD_N,
                      max_fz: float = BASELINE_MAX_FZ_N, min_quiet_s: float = BASELINE_MIN_QUIET_S,
                      ) -> tuple[np.ndarray, np.ndarray, float] | None:
    """Offset of an unloaded plate from its quiet, lowest-load periods.

    Parameters
    ----------
    force, moment
        (n, 3) force (N) and moment (any unit) of one plate, Z up.
    rate
        Sampling rate (Hz).

    Returns
    -------
    (force_offset (3,), moment_offset (3,), quiet_seconds) or ``None`` when no quiet
    period at an unloaded level exists (the plate is loaded the whole time, or too noisy).

    Notes
    -----
    The trial is cut into windows of ``window_s``; a window is quiet when the std of Fz is
    below ``quiet_std``.  Unloaded windows are the quiet ones whose mean Fz is within
    ``quiet_std`` of the lowest quiet mean and below ``max_fz`` in magnitude.  The offset is
    the median of those samples.
    """
    f = np.asarray(force, dtype=float)
    mo = np.asarray(moment, dtype=float)
    w = max(2, int(round(window_s * rate)))
    nw = f.shape[0] // w
    if nw == 0:
        return None
    fz = f[: nw * w, 2].reshape(nw, w)
    ok = np.all(np.isfinite(fz), axis=1)
    std = np.where(ok, np.std(fz, axis=1), np.inf)
    mean = np.where(ok, np.mean(fz, axis=1), np.inf)
    quiet = std < quiet_std
    if not quiet.any():
        return None
    low = mean[quiet].min()
    sel = quiet & (mean <= low + quiet_std) & (np.abs(mean) < max_fz)
    if sel.sum() * w / rate < min_quiet_s:
        return None
    idx = (np.nonzero(sel)[0][:, None] * w + np.arange(w)[None, :]).ravel()
    return np.median(f[idx], axis=0), np.median(mo[idx], axis=0), float(idx.size / rate)


def cop_and_free_moment(force: np.ndarray, moment: np.ndarray, centre: np.ndarray,
                        fz_threshold: float) -> tuple[np.ndarray, np.ndarray]:
    """Centre of pressure and free moment from a plate's force and moment about its centre.

    Parameters
    ----------
    force
        (n, 3) force on the body, N, lab frame with Z up.
    moment
        (n, 3) moment of that force about the plate surface centre, N·m, lab frame.
    centre
        (3,) plate surface centre, m, lab frame.
    fz_threshold
        COP and free moment are NaN where ``|Fz| < fz_threshold`` (N).

    Returns
    -------
    cop (n, 3) m, free_moment (n, 3) N·m (x, y = 0; z = moment about the vertical through the COP).

    Notes
    -----
    With the force applied at ``p = c + d`` on the surface (``d_z = 0``) plus a free moment
    ``Tz`` about the vertical: ``M = d x F + Tz e_z`` gives ``d_x = -M_y / F_z``,
    ``d_y = M_x / F_z`` and ``Tz = M_z - (d_x F_y - d_y F_x)``.
    """
    f = np.asarray(force, dtype=float)
    m = np.asarray(moment, dtype=float)
    loaded = np.abs(f[:, 2]) >= fz_threshold
    fz = np.where(loaded, f[:, 2], np.nan)
    dx = -m[:, 1] / fz
    dy = m[:, 0] / fz
    cop = np.column_stack([centre[0] + dx, centre[1] + dy, np.full(f.shape[0], centre[2])])
    cop[~loaded] = np.nan
    tz = m[:, 2] - (dx * f[:, 1] - dy * f[:, 0])
    free = np.column_stack([np.zeros(f.shape[0]), np.zeros(f.shape[0]), tz])
    free[~loaded] = np.nan
    return cop, free


_STRIKE = {"foot strike", "heel strike", "fs", "hs", "ic", "initial contact", "foot contact"}
_OFF = {"foot off", "toe off", "fo", "to", "tc", "final contact"}


def parse_event(label: str, context: str) -> tuple[str, str]:
    """Normalised (label, side) of a C3D event: 'Foot Strike'/'Foot Off' where recognised."""
    lab = label.strip()
    ctx = context.strip().lower()
    side = "left" if ctx.startswith("l") else "right" if ctx.startswith("r") else "general"
    core = lab.lower()
    if side == "general" and len(core) >= 3 and core[0] in "lr" and core[1:] in _STRIKE | _OFF:
        side = "left" if core[0] == "l" else "right"
        core = core[1:]
    if core in _STRIKE:
        return "Foot Strike", side
    if core in _OFF:
        return "Foot Off", side
    return lab, side


# ============================================================================ read
def read_c3d(path: str | os.PathLike, *, fz_threshold: float = CONTACT_THRESHOLD_N,
             subtract_baseline: bool | str = "auto", rotate_to_lab: bool = True, isolate: bool = True) -> Trial:
    """Read a C3D file into a :class:`~gaitlab.trial.Trial` (SI units, gaitlab lab frame).

    Parameters
    ----------
    path
        The ``.c3d`` file.
    fz_threshold
        COP and free moment are NaN where the plate's ``|Fz|`` is below this (N).
    subtract_baseline
        ``"auto"``: subtract each plate's unloaded offset when a quiet unloaded period is
        found (:func:`unloaded_baseline`); ``True``: required (InputError if a plate has
        none); ``False``: never.
    rotate_to_lab
        Rotate into the gaitlab frame (X progression, Y left, Z up; the rotation is in
        ``trial.lab_rotation``).  ``False`` keeps the file's axes.
    isolate
        Read with ezc3d in a memory/time-limited child process (default).

    Returns
    -------
    Trial
        markers (n, 3) m; analogs in file units (``analog_units``); force plates at the
        analog rate (force on the body N, COP m, free moment N·m, corners m); events in s
        from the file's first frame; subject mass (kg) / height (m) from PROCESSING;
        Plug-in Gait outputs in ``model_outputs`` with ``model_units``.

    Raises
    ------
    InputError
        Any structural problem (see :func:`gaitlab.io.c3d_guard.inspect_c3d`), ezc3d
        failure, unknown POINT:UNITS, implausible data.
    """
    p = Path(path)
    if not (isinstance(fz_threshold, int | float) and math.isfinite(fz_threshold) and fz_threshold >= 0):
        raise InputError(p, f"fz_threshold {fz_threshold!r}; expected a finite number >= 0 N", field="fz_threshold")
    if subtract_baseline not in ("auto", True, False):
        raise InputError(p, f"subtract_baseline {subtract_baseline!r}; expected 'auto', True or False",
                         field="subtract_baseline")
    raw = read_raw(p, isolate=isolate)
    return trial_from_raw(p, raw, fz_threshold=fz_threshold, subtract_baseline=subtract_baseline,
                          rotate_to_lab=rotate_to_lab)


def trial_from_raw(p: Path, raw: dict[str, Any], *, fz_threshold: float = CONTACT_THRESHOLD_N,
                   subtract_baseline: bool | str = "auto", rotate_to_lab: bool = True) -> Trial:
    """Convert :func:`read_raw` output into a Trial (see :func:`read_c3d`).

    Parameters
    ----------
    p
        The file ``raw`` was read from (named in every error).
    raw
        :func:`read_raw`'s dictionary (parameters, layout, points, residuals, analogs, platforms).
    fz_threshold, subtract_baseline, rotate_to_lab
        As in :func:`read_c3d`.
    """
    import ezc3d

    notes: list[str] = []
    params = raw["parameters"]
    layout: C3DLayout = raw["layout"]
    rate, unit, to_m = _point_rate_and_unit(p, params, raw)
    labels = _point_labels(params, raw["points"].shape[1], notes)
    markers_raw, model_raw, virtual_raw = _sort_points(p, labels, params, raw["points"], raw["residuals"], to_m,
                                                       notes)
    analog_rate, analogs, analog_units = _read_analogs(p, raw, params, notes)
    plates_raw = raw["platforms"]
    fp_channels = _plate_channel_names(params, plates_raw, analogs)
    if raw.get("plates_error"):
        notes.append(f"force platforms not extracted ({raw['plates_error']})")
    if raw.get("analogs_unwrapped"):
        notes.append("16-bit wrap-around undone in the force-platform channels "
                     + ", ".join(raw["analogs_unwrapped"]) + " (steps of more than half the 16-bit range)")
    rot = _lab_rotation(markers_raw, plates_raw, raw["points"].shape[2], rotate_to_lab, notes)
    markers = {k: v @ rot.T for k, v in markers_raw.items()}
    # landmarks of a UWA static calibration stored in PROCESSING (*RelTech), rebuilt from the triads (CAST)
    markers.update({k: v @ rot.T for k, v in uwa_landmarks(params, markers_raw, to_m, notes, p).items()
                    if k not in markers})
    plates = [_plate(p, k, pl, rot, analog_rate or rate, fz_threshold, subtract_baseline, notes)
              for k, pl in enumerate(plates_raw)]
    model_outputs, model_units = _model_outputs(model_raw, virtual_raw, params, to_m, rot, notes)

    first_frame = layout.first_frame - 1 if layout.first_frame >= 1 else 0
    start_time = first_frame / rate
    events = _events(params, start_time, notes)
    subject = _subject(params, notes)
    prov = make_provenance(p, f"gaitlab.io.c3d (ezc3d {getattr(ezc3d, '__version__', '?')})", "c3d", notes)
    prov.update({"processor": layout.processor, "data_format": "float" if layout.is_float else "int16",
                 "point_units": unit, "first_frame": first_frame, "force_plate_channels": fp_channels})
    return Trial(point_rate=rate, markers=markers, analog_rate=analog_rate, analogs=analogs,
                 analog_units=analog_units, force_plates=plates, events=events, subject=subject,
                 model_outputs=model_outputs, model_units=model_units, lab_rotation=rot, provenance=prov,
                 start_time=start_time)


def _point_rate_and_unit(p: Path, params: dict, raw: dict[str, Any]) -> tuple[float, str, float]:
    """POINT:RATE (Hz), POINT:UNITS (lower case) and its factor to metres."""
    rate = float(_first(params, "POINT", "RATE", raw["header"]["points"]["frame_rate"]))
    if not (math.isfinite(rate) and rate > 0):
        raise InputError(p, f"{rate!r}; expected a point rate > 0 Hz", field="POINT:RATE")
    unit = str(_first(params, "POINT", "UNITS", "mm") or "mm").strip().lower()
    if unit not in POINT_UNITS:
        raise InputError(p, f"'{unit}'; expected one of {sorted(POINT_UNITS)}", field="POINT:UNITS")
    return rate, unit, POINT_UNITS[unit]


def _point_labels(params: dict, n_points: int, notes: list[str]) -> list[str]:
    """One unique label per stored point (a note when POINT:LABELS has too many or too few)."""
    n_labels = len(_labels(params, "POINT", "LABELS", None))
    labels = _labels(params, "POINT", "LABELS", n_points)
    if n_labels > n_points:
        notes.append(f"POINT:LABELS has {n_labels} entries but the data hold {n_points} points; "
                     f"used the first {n_points}")
    elif n_labels < n_points:
        notes.append(f"POINT:LABELS has {n_labels} entries for {n_points} points; unnamed points numbered")
    return _unique(labels, "POINT", notes, "point")


def _sort_points(p: Path, labels: list[str], params: dict, pts: np.ndarray, res: np.ndarray, to_m: float,
                 notes: list[str]) -> tuple[dict[str, np.ndarray], dict[str, tuple[str, np.ndarray]],
                                            dict[str, np.ndarray]]:
    """Split the points into markers (m), Plug-in Gait outputs (group, raw values) and virtual points (m).

    Unlabelled trajectories (``*123``) are dropped with a note; a marker at exactly (0, 0, 0) is
    missing; a marker beyond :data:`MAX_COORDINATE_M` is an InputError (corrupt data block).
    """
    pig: dict[str, str] = {}
    for group in PIG_GROUPS:
        for name in _labels(params, "POINT", group, None):
            if name:
                pig[name] = group
    xyz = np.transpose(pts[:3], (1, 2, 0)).astype(float)  # (points, frames, 3)
    invalid = res[0] < 0
    xyz[invalid] = np.nan
    markers_raw: dict[str, np.ndarray] = {}
    model_raw: dict[str, tuple[str, np.ndarray]] = {}
    virtual_raw: dict[str, np.ndarray] = {}
    dropped_unlabelled: list[str] = []
    label_set = set(labels)
    for i, name in enumerate(labels):
        virtual = is_virtual_point(name, label_set)
        grp = pig.get(name) or pig.get(name.rstrip("V") if name.endswith("V") else name)
        if grp is None and _PIG_SUFFIX.search(name) and not virtual:
            grp = _suffix_group(name)
        if virtual and grp in (None, "SCALARS"):  # a position (segment origin / axis point), like a marker
            v = xyz[i] * to_m
            v[np.all(v == 0.0, axis=1)] = np.nan  # Nexus writes (0, 0, 0) where the segment is undefined
            virtual_raw[name] = v
        elif grp is not None:
            model_raw[name] = (grp, xyz[i])
        elif _UNLABELLED.match(name):
            dropped_unlabelled.append(name)
        else:
            m = xyz[i] * to_m
            zero = np.all(m == 0.0, axis=1)
            if zero.any():
                m[zero] = np.nan
                notes.append(f"marker {name}: {int(zero.sum())} frames at exactly (0, 0, 0) treated as missing")
            markers_raw[name] = m
    if virtual_raw:
        vn = list(virtual_raw)
        notes.append(f"{len(vn)} Plug-in Gait virtual segment points kept in model_outputs (m, lab frame: "
                     f"{', '.join(vn[:8])}{', ...' if len(vn) > 8 else ''})")
    if dropped_unlabelled:
        notes.append(f"{len(dropped_unlabelled)} unlabelled trajectories dropped ({', '.join(dropped_unlabelled)})")
    for name, m in markers_raw.items():
        big = np.nanmax(np.abs(m)) if np.isfinite(m).any() else 0.0
        if big > MAX_COORDINATE_M:
            raise InputError(p, f"marker {name} reaches {big:.3g} m; expected |coordinate| < "
                             f"{MAX_COORDINATE_M:g} m (corrupt data block?)", field="POINT:DATA")
    return markers_raw, model_raw, virtual_raw


def _read_analogs(p: Path, raw: dict[str, Any], params: dict, notes: list[str]
                  ) -> tuple[float | None, dict[str, np.ndarray], dict[str, str]]:
    """(analog rate Hz or None, label -> samples, label -> unit); non-finite or absurd values refused."""
    an = raw["analogs"]
    n_ch = an.shape[1] if an.ndim == 3 else 0
    rate = _first(params, "ANALOG", "RATE", raw["header"]["analogs"]["frame_rate"]) if n_ch else None
    analog_rate = float(rate) if rate else None
    analogs: dict[str, np.ndarray] = {}
    analog_units: dict[str, str] = {}
    if n_ch:
        if not np.all(np.isfinite(an)):
            raise InputError(p, "non-finite analog samples; expected finite numbers (corrupt data block?)",
                             field="ANALOG:DATA")
        big = float(np.max(np.abs(an))) if an.size else 0.0
        if big > MAX_ANALOG_VALUE:
            raise InputError(p, f"analog value {big:.3g}; expected |value| < {MAX_ANALOG_VALUE:g} "
                             "(corrupt data block?)", field="ANALOG:DATA")
        alabels = _unique(_labels(params, "ANALOG", "LABELS", n_ch), "CH", notes, "analog")
        aunits = _labels(params, "ANALOG", "UNITS", n_ch)
        for j, name in enumerate(alabels):
            analogs[name] = an[0, j].astype(float)
            analog_units[name] = aunits[j]
    return analog_rate, analogs, analog_units


def _plate_channel_names(params: dict, plates_raw: list, analogs: dict[str, np.ndarray]) -> list[list[str]]:
    """Per force plate, the analog labels FORCE_PLATFORM:CHANNEL names (1-based indices)."""
    fp_channels: list[list[str]] = []
    chan = _param(params, "FORCE_PLATFORM", "CHANNEL")
    if plates_raw and chan is not None and analogs:
        ch = np.asarray(chan, dtype=int).reshape(-1, len(plates_raw)) if np.asarray(chan).ndim < 2 \
            else np.asarray(chan, dtype=int)
        names_list = list(analogs)
        for k in range(min(ch.shape[1], len(plates_raw))):
            fp_channels.append([names_list[i - 1] for i in ch[:, k] if 1 <= i <= len(names_list)])
    return fp_channels


def _lab_rotation(markers_raw: dict[str, np.ndarray], plates_raw: list, n_frames: int, rotate_to_lab: bool,
                  notes: list[str]) -> np.ndarray:
    """(3, 3) rotation from the file's frame to gaitlab's lab frame (Z up, walking along +X)."""
    if not rotate_to_lab:
        return np.eye(3)
    corners_file = [np.asarray(pl["corners"], dtype=float) * POINT_UNITS.get(str(pl["unit_position"]).lower(), 1e-3)
                    for pl in plates_raw]  # m, like the markers
    marker_stack = np.stack([m.T for m in markers_raw.values()]) if markers_raw else np.empty((0, 3, n_frames))
    up_axis, up_sign, method = detect_vertical(corners_file, marker_stack)
    r_up = rotation_to_z_up(up_axis, up_sign)
    if markers_raw:
        trunk = trunk_trajectory(markers_raw) @ r_up.T
        r_prog = progression_rotation(trunk)
    else:
        r_prog = np.eye(3)
    rot = (r_prog @ r_up).round(12)
    notes.append(f"vertical axis {'+-'[up_sign < 0]}{'XYZ'[up_axis]} ({method}); "
                 f"lab_rotation {rot.astype(int).tolist() if np.allclose(rot, rot.round()) else rot.tolist()}")
    return rot


def _model_outputs(model_raw: dict[str, tuple[str, np.ndarray]], virtual_raw: dict[str, np.ndarray], params: dict,
                   to_m: float, rot: np.ndarray, notes: list[str]) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """Plug-in Gait outputs in SI units, and the virtual points in the lab frame (m)."""
    model_outputs: dict[str, np.ndarray] = {}
    model_units: dict[str, str] = {}
    for name, (grp, arr) in model_raw.items():
        val, unit_out = _pig_units(name, grp, arr, params, to_m)
        model_outputs[name] = val
        model_units[name] = unit_out
    for name, v in virtual_raw.items():
        model_outputs[name] = v @ rot.T
        model_units[name] = "m"
    if any(g == "MOMENTS" for g, _ in model_raw.values()):
        mu = str(_first(params, "POINT", "MOMENT_UNITS", "Nmm"))
        notes.append(f"Plug-in Gait moments labelled '{mu}' are body-mass normalised by Nexus: converted "
                     "N.mm/kg -> N.m/kg")
    return model_outputs, model_units


def _suffix_group(name: str) -> str:
    base = name[:-1] if name.endswith("V") else name
    if base.endswith(("Angles", "Angle")):
        return "ANGLES"
    if base.endswith("Moment"):
        return "MOMENTS"
    if base.endswith("Power"):
        return "POWERS"
    if base.endswith(("Force", "GRF")):
        return "FORCES"
    return "SCALARS"


def _pig_units(name: str, grp: str, arr: np.ndarray, params: dict, to_m: float) -> tuple[np.ndarray, str]:
    """Convert a Plug-in Gait output to SI (per kg where Nexus normalises)."""
    a = np.array(arr, dtype=float)
    if grp == "ANGLES":
        au = str(_first(params, "POINT", "ANGLE_UNITS", "deg")).lower()
        return (np.deg2rad(a), "rad") if au.startswith("deg") else (a, "rad")
    if grp == "MOMENTS":
        mu = str(_first(params, "POINT", "MOMENT_UNITS", "Nmm")).lower().replace(" ", "")
        return (a / 1000.0, "N.m/kg") if mu in ("nmm", "n.mm", "n*mm") else (a, "N.m/kg")
    if grp == "POWERS":
        return a, "W/kg"
    if grp == "FORCES":
        if "Normalised" in name:
            return a, "%BW"
        return a, "N/kg"
    su = str(_first(params, "POINT", "SCALAR_UNITS", "") or "")
    if su.lower() in POINT_UNITS:
        return a * POINT_UNITS[su.lower()], "m"
    return a, su or "as stored"


def _plate(p: Path, k: int, pl: dict, rot: np.ndarray, rate: float, fz_threshold: float,
           subtract_baseline: bool | str, notes: list[str]) -> ForcePlate:
    f_scale = 1.0 if str(pl["unit_force"]).upper() == "N" else 1.0
    m_unit = str(pl["unit_moment"]).lower()
    m_scale = 1e-3 if m_unit in ("nmm", "n.mm") else 1.0
    pos_scale = POINT_UNITS.get(str(pl["unit_position"]).lower(), 1e-3)
    force = (np.asarray(pl["force"], dtype=float).T * f_scale) @ rot.T
    moment = (np.asarray(pl["moment"], dtype=float).T * m_scale) @ rot.T
    corners = (np.asarray(pl["corners"], dtype=float).T * pos_scale) @ rot.T
    if not (np.all(np.isfinite(force)) and np.all(np.isfinite(moment))):
        raise InputError(p, f"force platform {k + 1}: non-finite force/moment samples; expected finite",
                         field="FORCE_PLATFORM")
    loaded = np.abs(force[:, 2]) > max(fz_threshold, SIGN_CHECK_FZ_N)
    if loaded.any() and np.median(force[loaded, 2]) < 0:
        force, moment = -force, -moment
        notes.append(f"force platform {k + 1}: vertical force negative under load; negated to force on the body")
    if subtract_baseline:
        base = unloaded_baseline(force, moment, rate)
        if base is None:
            if subtract_baseline is True:
                raise InputError(p, f"force platform {k + 1}: no quiet unloaded period found; expected at least "
                                 f"{BASELINE_MIN_QUIET_S} s with |Fz| < {BASELINE_MAX_FZ_N} N to subtract a "
                                 "baseline", field="FORCE_PLATFORM")
            notes.append(f"force platform {k + 1}: no quiet unloaded period; baseline not subtracted")
        else:
            f0, m0, quiet = base
            force = force - f0
            moment = moment - m0
            if np.abs(f0).max() >= 0.5:
                notes.append(f"force platform {k + 1}: unloaded baseline subtracted, F0 = "
                             f"({f0[0]:.2f}, {f0[1]:.2f}, {f0[2]:.2f}) N from {quiet:.2f} s quiet")
    centre = corners.mean(axis=0)
    cop, free = cop_and_free_moment(force, moment, centre, fz_threshold)
    return ForcePlate(force=force, cop=cop, free_moment=free, corners=corners, rate=rate, name=f"FP{k + 1}")


def _events(params: dict, start_time: float, notes: list[str]) -> list[Event]:
    ev = params.get("EVENT")
    if not ev:
        return []
    times = np.asarray(ev.get("TIMES", np.empty((2, 0))), dtype=float)
    if times.ndim == 1:
        times = times.reshape(2, -1) if times.size % 2 == 0 else times[None, :]
    n = times.shape[1] if times.size else 0
    used = ev.get("USED")
    if used is not None and np.asarray(used).size:
        n = min(n, int(np.asarray(used).ravel()[0]))
    labels = [str(s) for s in ev.get("LABELS", [])] + [""] * n
    contexts = [str(s) for s in ev.get("CONTEXTS", [])] + [""] * n
    out = []
    empty = 0
    for i in range(n):
        t = times[0, i] * 60.0 + times[1, i] if times.shape[0] >= 2 else times[0, i]
        if not math.isfinite(t):
            notes.append(f"event {i} has a non-finite time; skipped")
            continue
        label, side = parse_event(labels[i], contexts[i])
        if not label:
            empty += 1
        out.append(Event(label=label, side=side, time=float(t - start_time)))
    if empty:
        notes.append(f"{empty} events with empty labels kept")
    if start_time:
        notes.append(f"event times re-based by -{start_time:.4f} s (first frame of the file)")
    return sorted(out, key=lambda e: e.time)


#: Plug-in Gait ``PROCESSING`` subject parameters read into :attr:`gaitlab.trial.Subject.measurements`:
#: parameter -> (measurement key, file units per SI unit, plausible SI range).  Vicon Plug-in Gait Reference
#: Guide: lengths in mm, StaticPlantFlex, ThighRotation and ShankRotation in rad.
PIG_PROCESSING = {
    "LLegLength": ("leg_length_left", 1000.0, 0.3, 1.5), "RLegLength": ("leg_length_right", 1000.0, 0.3, 1.5),
    "LAsisTrocanterDistance": ("asis_trochanter_left", 1000.0, 0.01, 0.3),
    "RAsisTrocanterDistance": ("asis_trochanter_right", 1000.0, 0.01, 0.3),
    "LKneeWidth": ("knee_width_left", 1000.0, 0.02, 0.3), "RKneeWidth": ("knee_width_right", 1000.0, 0.02, 0.3),
    "LAnkleWidth": ("ankle_width_left", 1000.0, 0.02, 0.3), "RAnkleWidth": ("ankle_width_right", 1000.0, 0.02, 0.3),
    "InterAsisDistance": ("inter_asis", 1000.0, 0.1, 0.5),
    "MarkerDiameter": ("marker_diameter", 1000.0, 0.002, 0.05),
    "LStaticPlantFlex": ("static_plantar_flexion_left", 1.0, -1.0, 1.0),
    "RStaticPlantFlex": ("static_plantar_flexion_right", 1.0, -1.0, 1.0),
    # thigh / shank wand rotation offsets of the static (KAD) calibration, rad: used by the chord function
    "LThighRotation": ("thigh_rotation_left", 1.0, -math.pi, math.pi),
    "RThighRotation": ("thigh_rotation_right", 1.0, -math.pi, math.pi),
    "LShankRotation": ("shank_rotation_left", 1.0, -math.pi, math.pi),
    "RShankRotation": ("shank_rotation_right", 1.0, -math.pi, math.pi),
    # ankle abduction / adduction offset of the ankle centre (Plug-in Gait / CGM 2.x, rad; CGM 2.4's static with
    # medial malleoli sets it): used by the chord function of the ankle (gaitlab.kinematics.ANKLE_ABADD_SIGN)
    "LAnkleAbAdd": ("ankle_abadd_left", 1.0, -math.pi, math.pi),
    "RAnkleAbAdd": ("ankle_abadd_right", 1.0, -math.pi, math.pi),
}


def _subject(params: dict, notes: list[str]) -> Subject:
    proc = params.get("PROCESSING", {})
    mass = height = None
    # Plug-in Gait writes Bodymass; other models BodyMass (MOtoNMS Fast_Walking.c3d): the key in any case
    mass_key = "Bodymass" if "Bodymass" in proc else next((k for k in proc if str(k).lower() == "bodymass"), None)
    if mass_key is not None:
        v = float(np.asarray(proc[mass_key]).ravel()[0])
        mass = v if math.isfinite(v) and v > 0 else None
        if mass is None:
            notes.append(f"PROCESSING:{mass_key} {v:g} kg ignored; expected > 0 kg (0 means not set)")
    if "Height" in proc:
        v = float(np.asarray(proc["Height"]).ravel()[0])
        if math.isfinite(v) and v > 0:
            height = v / 1000.0 if v > 3.0 else v
            if v > 3.0:
                notes.append("PROCESSING:Height in mm converted to m")
    measurements: dict[str, float] = {}
    for key, (field_name, per_si, lo, hi) in PIG_PROCESSING.items():
        if key not in proc:
            continue
        try:
            v = float(np.asarray(proc[key], dtype=float).ravel()[0])
        except (TypeError, ValueError, IndexError):
            notes.append(f"PROCESSING:{key} is not a number; ignored")
            continue
        if v == 0.0 and lo > 0:
            continue  # Nexus: 0 = not measured
        si = v / per_si
        if math.isfinite(si) and lo <= si <= hi:
            measurements[field_name] = si
        else:
            notes.append(f"PROCESSING:{key} = {v:g} ignored; expected {lo * per_si:g} to {hi * per_si:g}")
    name = ""
    subj = params.get("SUBJECTS", {})
    if subj.get("NAMES"):
        names = subj["NAMES"]
        name = str(names[0] if isinstance(names, list) else names).strip()
    return Subject(mass=mass, height=height, name=name, measurements=measurements)


# ============================================================================ write
#: Most frames write_c3d accepts: ezc3d 1.7.2 writes a 70000-frame trial as 65535 frames (measured).
MAX_WRITE_FRAMES = 65535
#: Most events write_c3d accepts: a C3D parameter dimension is one byte, and with 256 or more events ezc3d 1.7.2
#: writes EVENT parameters it then refuses to read ("The format is not standard"); measured 2026-12.
MAX_WRITE_EVENTS = 255
#: Most analog channels write_c3d accepts when it writes force plates: with 256 or more (e.g. 43 plates x 6
#: channels) ezc3d 1.7.2 writes a file it refuses to read ("The format is not standard"); measured 2026-12.
MAX_WRITE_ANALOG_CHANNELS_WITH_PLATES = 255
#: Plug-in Gait output groups written back with the units Nexus uses (inverse of the reader).
_PIG_WRITE = {"rad": ("ANGLES", 180.0 / np.pi), "N.m/kg": ("MOMENTS", 1000.0), "W/kg": ("POWERS", 1.0),
              "N/kg": ("FORCES", 1.0), "%BW": ("FORCES", 1.0)}


def plate_reference_frame(corners_mm: np.ndarray) -> np.ndarray:
    """Plate axes as ezc3d derives them from the corners (columns x, y, z in the lab frame).

    Parameters
    ----------
    corners_mm
        (3, 4) corners in the lab frame (any unit).

    Returns
    -------
    (3, 3) rotation ``R`` with ``F_lab = R @ F_plate``: x along corner 1 -> corner 0,
    z = x cross (corner 3 -> corner 0), y = z cross x.
    """
    c = np.asarray(corners_mm, dtype=float)
    ax = c[:, 0] - c[:, 1]
    ay = c[:, 0] - c[:, 3]
    az = np.cross(ax, ay)
    ay = np.cross(az, ax)
    r = np.column_stack([ax / np.linalg.norm(ax), ay / np.linalg.norm(ay), az / np.linalg.norm(az)])
    return r


def write_c3d(trial: Trial, path: str | os.PathLike) -> Path:
    """Write a Trial as a C3D file (Intel, float), atomically.

    What is written: markers (mm, residual -1 where missing), model outputs as Plug-in
    Gait points (deg, N·mm/kg, W/kg, N/kg) with POINT:ANGLES/MOMENTS/POWERS/FORCES,
    analog channels with their units, each force plate as a type-2 platform of six analog
    channels (force on the body in N and its moment about the plate centre in N·mm, in the
    plate axes ezc3d derives from the corners, origin at the surface centre), events
    (EVENT:CONTEXTS/LABELS/TIMES, times from the original capture start), subject mass
    and height (mm) in PROCESSING, and the first frame in the header so event times
    re-base the same way on reading.

    Analog channels the reader recorded as force-plate channels
    (``provenance["force_plate_channels"]``) are replaced by the plate channels written
    from ``trial.force_plates``, so reading the file back yields the same channels.

    Parameters
    ----------
    trial
        Trial in SI units, gaitlab lab frame.
    path
        Output ``.c3d`` path.

    Returns
    -------
    Path of the written file.
    """
    import ezc3d

    p = Path(path)
    src = trial.provenance.get("source")
    rate = _check_writable(trial, src)
    c = ezc3d.c3d()
    _add_points(c, trial, src, rate)
    _add_analogs_and_plates(c, trial, src, rate)
    _add_events_and_subject(c, trial)
    _save_atomically(c, p, trial, rate)
    return p


def _check_writable(trial: Trial, src: Any) -> float:
    """The point rate (Hz), once the trial is known to fit what ezc3d can write and read back."""
    n = trial.n_frames
    rate = float(trial.point_rate)
    if not (math.isfinite(rate) and rate > 0):
        raise InputError(src, f"point rate {rate!r}; expected > 0 Hz", field="point_rate")
    if n > MAX_WRITE_FRAMES:
        raise InputError(src, f"{n} frames; expected at most {MAX_WRITE_FRAMES} (ezc3d 1.7.2 writes a 16-bit "
                         "frame count and silently truncates longer trials)", field="frames")
    if len(trial.events) > MAX_WRITE_EVENTS:
        raise InputError(src, f"{len(trial.events)} events; expected at most {MAX_WRITE_EVENTS} (C3D parameter "
                         "dimensions are one byte: ezc3d would write a file it cannot read); write fewer events, "
                         "or keep the whole trial with Trial.save", field="events")
    return rate


def _add_points(c: Any, trial: Trial, src: Any, rate: float) -> None:
    """Markers (mm) and model outputs (Plug-in Gait units and groups) into the ezc3d object ``c``."""
    n = trial.n_frames
    names = list(trial.markers) + list(trial.model_outputs)
    pts = np.zeros((4, len(names), n))
    resid = np.zeros((1, len(names), n))
    for i, name in enumerate(trial.markers):
        m = np.asarray(trial.markers[name], dtype=float)
        if m.shape != (n, 3):
            raise InputError(src, f"marker {name} has shape {m.shape}; expected ({n}, 3)", field="markers")
        pts[:3, i] = (m * 1000.0).T
    groups: dict[str, list[str]] = {}
    grp: str | None
    for j, name in enumerate(trial.model_outputs):
        i = len(trial.markers) + j
        unit = trial.model_units.get(name, "")
        grp, factor = _PIG_WRITE.get(unit, ("SCALARS", 1000.0 if unit == "m" else 1.0))
        if unit == "m" and is_virtual_point(name, set(trial.model_outputs)):
            grp = None  # a virtual segment point: a plain point in mm, recognised by its name on reading
        else:
            groups.setdefault(grp, []).append(name)
        pts[:3, i] = (np.asarray(trial.model_outputs[name], dtype=float) * factor).T
    missing = ~np.all(np.isfinite(pts[:3]), axis=0)
    pts[:3][:, missing] = 0.0
    pts[3] = 1.0
    resid[0][missing] = -1.0
    c["parameters"]["POINT"]["RATE"]["value"] = [rate]
    c["parameters"]["POINT"]["LABELS"]["value"] = tuple(names)
    c["parameters"]["POINT"]["UNITS"]["value"] = ["mm"]
    c["data"]["points"] = pts
    c["data"]["meta_points"] = {"residuals": resid, "camera_masks": np.zeros((7, len(names), n), dtype=bool)}
    if groups:
        c.add_parameter("POINT", "ANGLE_UNITS", ["deg"])
        c.add_parameter("POINT", "MOMENT_UNITS", ["Nmm"])
        c.add_parameter("POINT", "POWER_UNITS", ["W"])
        c.add_parameter("POINT", "FORCE_UNITS", ["N"])
        for grp, members in groups.items():
            c.add_parameter("POINT", grp, list(members))


def _plate_channels(fp: ForcePlate, k: int, src: Any, n_an: int, a_rate: float, fp_channels: set[str],
                    original: list) -> tuple[list[str], np.ndarray, np.ndarray, np.ndarray]:
    """Six type-2 channels of force plate ``k``: (labels, force N (n, 3), moment N·mm (n, 3), corners mm (3, 4)).

    Force on the body and its moment about the plate centre, in the plate axes ezc3d derives
    from the corners; labels as the reader recorded them (``original``) or ``FPk_Fx`` ... .
    """
    if fp.rate != a_rate or fp.force.shape[0] != n_an:
        raise InputError(src, f"force plate {k + 1} has {fp.force.shape[0]} samples at {fp.rate} Hz; expected "
                         f"{n_an} at the analog rate {a_rate} Hz", field="force_plates")
    corners = np.asarray(fp.corners, dtype=float) * 1000.0  # (4, 3) mm
    if corners.shape != (4, 3) or not np.all(np.isfinite(corners)):
        raise InputError(src, f"force plate {k + 1} corners {corners.shape}; expected 4 finite corners",
                         field="force_plates")
    centre = corners.mean(axis=0) / 1000.0
    force = np.nan_to_num(np.asarray(fp.force, dtype=float))
    cop = np.asarray(fp.cop, dtype=float)
    free = np.nan_to_num(np.asarray(fp.free_moment, dtype=float))
    arm = np.where(np.isfinite(cop), cop - centre, 0.0)
    arm[:, 2] = 0.0
    moment = np.cross(arm, force) + free * np.array([0.0, 0.0, 1.0])
    r = plate_reference_frame(corners.T)
    f_plate = force @ r  # rows: R.T @ f
    m_plate = (moment * 1000.0) @ r
    base = f"FP{k + 1}_" if not fp_channels else ""
    names6 = [f"{base}F{a}{k + 1}" if base == "" else f"{base}F{a}" for a in "xyz"] + \
             [f"{base}M{a}{k + 1}" if base == "" else f"{base}M{a}" for a in "xyz"]
    if k < len(original) and len(original[k]) == 6:
        names6 = list(original[k])
    return names6, f_plate, m_plate, corners.T


def _add_analogs_and_plates(c: Any, trial: Trial, src: Any, rate: float) -> None:
    """Analog channels with their units and each force plate as a type-2 platform of six channels."""
    n = trial.n_frames
    plates = trial.force_plates
    plate_rates = {fp.rate for fp in plates}
    a_rate = trial.analog_rate or (plate_rates.pop() if len(plate_rates) == 1 else None)
    original = trial.provenance.get("force_plate_channels", [])
    fp_channels = {lab for grp in original for lab in grp}
    if not a_rate:
        if plates:
            raise InputError(src, "force plates without an analog rate; expected trial.analog_rate",
                             field="analog_rate")
        return
    labels: list[str] = []
    units: list[str] = []
    columns: list[np.ndarray] = []
    ratio = a_rate / rate
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        raise InputError(src, f"analog rate {a_rate} Hz is not an integer multiple of the point rate {rate} Hz; "
                         "expected a multiple (C3D stores whole analog samples per frame)", field="analog_rate")
    n_an = n * int(round(ratio))
    for name, v in trial.analogs.items():
        if name in fp_channels and plates:
            continue
        v = np.asarray(v, dtype=float)
        if v.shape != (n_an,):
            raise InputError(src, f"analog {name} has {v.shape[0]} samples; expected {n_an}", field="analogs")
        labels.append(name)
        units.append(trial.analog_units.get(name, ""))
        columns.append(v)
    channel_idx = []
    corners_all, origins = [], []
    for k, fp in enumerate(plates):
        names6, f_plate, m_plate, corners = _plate_channels(fp, k, src, n_an, a_rate, fp_channels, original)
        idx = []
        for j, nm in enumerate(names6):
            labels.append(nm)
            units.append("N" if j < 3 else "Nmm")
            columns.append(f_plate[:, j] if j < 3 else m_plate[:, j - 3])
            idx.append(len(labels))
        channel_idx.append(idx)
        corners_all.append(corners)
        origins.append([0.0, 0.0, 0.0])
    if plates and len(labels) > MAX_WRITE_ANALOG_CHANNELS_WITH_PLATES:
        raise InputError(src, f"{len(labels)} analog channels ({len(plates)} force plates x 6 + "
                         f"{len(labels) - 6 * len(plates)} others); expected at most "
                         f"{MAX_WRITE_ANALOG_CHANNELS_WITH_PLATES} with force plates (ezc3d 1.7.2 cannot read "
                         "the file back)", field="analogs")
    if len(labels) * int(round(ratio)) > 65535:
        raise InputError(src, f"{len(labels)} analog channels x {int(round(ratio))} samples per frame; expected at "
                         "most 65535 analog samples per frame (16-bit C3D header word)", field="analogs")
    c["parameters"]["ANALOG"]["RATE"]["value"] = [float(a_rate)]
    c["parameters"]["ANALOG"]["LABELS"]["value"] = tuple(labels)
    c["parameters"]["ANALOG"]["UNITS"]["value"] = tuple(units)
    c["data"]["analogs"] = np.stack(columns)[None] if columns else np.zeros((1, 0, n_an))
    if plates:
        c["parameters"]["FORCE_PLATFORM"]["USED"]["value"] = [len(plates)]
        c["parameters"]["FORCE_PLATFORM"]["TYPE"]["value"] = [2] * len(plates)
        c["parameters"]["FORCE_PLATFORM"]["ZERO"]["value"] = [0, 0]
        c["parameters"]["FORCE_PLATFORM"]["CORNERS"]["value"] = np.stack(corners_all, axis=-1)
        c["parameters"]["FORCE_PLATFORM"]["ORIGIN"]["value"] = np.array(origins).T
        c["parameters"]["FORCE_PLATFORM"]["CHANNEL"]["value"] = np.array(channel_idx, dtype=int).T


def _add_events_and_subject(c: Any, trial: Trial) -> None:
    """Events (times from the original capture start) and the subject's PROCESSING parameters."""
    if trial.events:
        c.add_parameter("EVENT", "USED", [len(trial.events)])
        c.add_parameter("EVENT", "CONTEXTS", [e.side.capitalize() for e in trial.events])
        c.add_parameter("EVENT", "LABELS", [e.label for e in trial.events])
        c.add_parameter("EVENT", "TIMES", np.array([[0.0] * len(trial.events),
                                                    [e.time + trial.start_time for e in trial.events]]))
    if trial.subject.mass is not None:
        c.add_parameter("PROCESSING", "Bodymass", [float(trial.subject.mass)])
    if trial.subject.height is not None:
        c.add_parameter("PROCESSING", "Height", [float(trial.subject.height) * 1000.0])
    for key, (field_name, per_si, _, _) in PIG_PROCESSING.items():
        value = trial.subject.measurements.get(field_name)
        if value is not None:
            c.add_parameter("PROCESSING", key, [float(value) * per_si])


def _save_atomically(c: Any, p: Path, trial: Trial, rate: float) -> None:
    """Write ``c`` to a temporary file beside ``p``, set the header's first frame, rename."""
    import struct
    import tempfile

    n = trial.n_frames
    p.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".c3d", dir=p.parent)
    os.close(fd)
    try:
        c.write(tmp)
        first = int(round(trial.start_time * rate))
        if 0 < first and first + n <= 65535:
            with open(tmp, "r+b") as fh:  # header words 4/5: first/last frame, 1-based (ezc3d writes Intel)
                fh.seek(6)
                fh.write(struct.pack("<HH", first + 1, first + n))
                fh.flush()
                os.fsync(fh.fileno())
        os.replace(tmp, p)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
