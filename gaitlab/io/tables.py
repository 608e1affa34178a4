"""Readers for reference text tables: leg2d, Winter, gaitmap, BiomecII, Bruijn CoP, D-Flow GRF, gaitkit.

Every reader returns SI units in gaitlab's lab frame (X = progression, Y = left, Z = up) and
records the rotation from the file's frame in :attr:`gaitlab.trial.Trial.lab_rotation`
(``x_gaitlab = R @ x_file``).  The sagittal 2-D files (leg2d, Winter) have X forward and Y up;
their markers become ``(x, 0, y)``.

The small text-parsing helpers at the top (:func:`read_text`, :func:`parse_numeric`,
:func:`check_rate`) are shared with :mod:`gaitlab.io.opensim` and :mod:`gaitlab.io.cortex`.
They never ``eval`` anything, refuse files above :data:`MAX_TEXT_BYTES`, and turn every
problem (empty file, ragged row, non-numeric cell, NaN-only column, absurd rate) into an
:class:`gaitlab.errors.InputError` naming the file, the line or column, and what was expected.

Formats, frames, units and gotchas are described in ``docs/io_text_formats.md``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from gaitlab.errors import InputError
from gaitlab.trial import ForcePlate, Subject, Trial, make_provenance

#: Largest text file any reader accepts (bytes).  The biggest real file used here is 1.8 MB.
MAX_TEXT_BYTES = 256 * 1024 * 1024
#: Sampling rates outside this range (Hz) are refused as absurd.
MIN_RATE_HZ = 0.1
MAX_RATE_HZ = 100_000.0
#: Default |vertical force| threshold (N) below which the centre of pressure is undefined (NaN).
COP_THRESHOLD_N = 20.0

#: Body mass of the leg2d test subject, kg.  Source: csu-hmc/GaitAnalysisToolKit,
#: gaitanalysis/octave/2d_inverse_dynamics/tests/test_leg2d.m (``bodymass = 67.2``, "subject 7
#: from the HBM paper"), the value used to normalise the force plate data for refresults.mat.
LEG2D_SUBJECT_MASS_KG = 67.2
#: leg2d marker order (leg2d.m header): shoulder, greater trochanter, lateral femoral epicondyle,
#: lateral malleolus, heel, head of 5th metatarsal.
LEG2D_MARKERS = ("RSHO", "RGTRO", "RLEK", "RLM", "RHEE", "RMT5")
LEG2D_FP_COLUMNS = ("FP2.ForX", "FP2.ForY", "FP2.MomZ")
#: Column names of the leg2d reference results (refresults.mat, 15 columns, leg2d.m outputs).
LEG2D_REFERENCE_COLUMNS = (
    "hip_angle_rad", "knee_angle_rad", "ankle_angle_rad",
    "hip_vel_rad_s", "knee_vel_rad_s", "ankle_vel_rad_s",
    "hip_moment_Nm_kg", "knee_moment_Nm_kg", "ankle_moment_Nm_kg",
    "hip_Fx_N_kg", "hip_Fy_N_kg", "knee_Fx_N_kg", "knee_Fy_N_kg", "ankle_Fx_N_kg", "ankle_Fy_N_kg",
)

#: Winter (2009), Biomechanics and Motor Control of Human Movement, 4th ed., Appendix A
#: (Table A.1): sampling interval of the walking trial, s (69.9 Hz).
WINTER_DT_S = 0.0143
#: gaitlab names of the 8 Winter markers, in file order (right side).  Table A.1 labels:
#: rib cage, hip, knee, fibula, ankle, heel, MT5, toe; wn35b labels: shoulder, hip, tib.epic.,
#: knee, ankle, heel, ball, toes (see docs/io_text_formats.md for the correspondence).
WINTER_MARKERS = ("RRIB", "RHIP", "RKNE", "RFIB", "RANK", "RHEE", "RMT5", "RTOE")

#: Rotation from a sagittal / OpenSim frame (X forward, Y up, Z right) into gaitlab's.
R_YUP_XFWD = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


# ============================================================================ helpers
def read_text(path: str | Path, max_bytes: int = MAX_TEXT_BYTES) -> str:
    """The whole text of ``path`` (UTF-8, falling back to Latin-1), refusing empty / huge files."""
    p = Path(path)
    if not p.exists():
        raise InputError(p, "file not found")
    if not p.is_file():
        raise InputError(p, "not a regular file")
    size = p.stat().st_size
    if size == 0:
        raise InputError(p, "empty file; expected a text table")
    if size > max_bytes:
        raise InputError(p, f"file is {size} bytes; refusing text tables larger than {max_bytes} bytes")
    raw = p.read_bytes()
    if b"\x00" in raw[:65536]:
        raise InputError(p, "binary content (NUL bytes); expected a text table")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        text = raw.decode("latin-1")
    if not text.strip():
        raise InputError(p, "file holds only whitespace; expected a text table")
    return text


def split_row(line: str, sep: str | None) -> list[str]:
    """Cells of one line: ``sep=None`` splits on runs of whitespace, otherwise on ``sep`` (cells stripped)."""
    if sep is None:
        return line.split()
    return [c.strip() for c in line.rstrip("\r\n").split(sep)]


def parse_numeric(path: str | Path, rows: Sequence[tuple[int, Sequence[str]]], columns: Sequence[str],
                  empty_is_nan: bool = False, min_rows: int = 1) -> np.ndarray:
    """Parse already split rows into a float array, with an exact error for the first bad cell.

    Parameters
    ----------
    path
        File the rows come from (for error messages).
    rows
        ``(line_number, cells)`` pairs, line numbers 1-based.
    columns
        One name per expected column.
    empty_is_nan
        Accept empty cells as missing values (NaN), e.g. TRC gaps.
    min_rows
        Fewer data rows than this is an error.

    Returns
    -------
    (n_rows, n_columns) float64 array, in the file's units.
    """
    ncol = len(columns)
    if len(rows) < min_rows:
        raise InputError(path, f"{len(rows)} data rows; expected at least {min_rows}", field="data")
    out = np.empty((len(rows), ncol))
    for i, (lineno, cells) in enumerate(rows):
        if len(cells) != ncol:
            if empty_is_nan and len(cells) < ncol:  # trailing empty cells dropped by the writer
                cells = list(cells) + [""] * (ncol - len(cells))
            elif len(cells) > ncol and all(c == "" for c in cells[ncol:]):  # trailing separators
                cells = cells[:ncol]
            else:
                raise InputError(path, f"line {lineno} has {len(cells)} cells; expected {ncol} "
                                 f"(one per column {list(columns)[:6]}...)", field="data")
        for j, c in enumerate(cells):
            if c == "" and empty_is_nan:
                out[i, j] = np.nan
                continue
            try:
                v = float(c)
            except ValueError:
                raise InputError(path, f"line {lineno}: cell {c[:30]!r} is not a number; expected a decimal "
                                 "number", field=str(columns[j])) from None
            if math.isinf(v):
                raise InputError(path, f"line {lineno}: infinite value; expected a finite number",
                                 field=str(columns[j]))
            out[i, j] = v
    return out


def require_finite_columns(path: str | Path, data: np.ndarray, columns: Sequence[str]) -> None:
    """Refuse columns that hold no finite value at all."""
    ok = np.isfinite(data).any(axis=0)
    for j in np.flatnonzero(~ok):
        raise InputError(path, "column holds no finite value (all NaN/empty); expected data", field=str(columns[j]))


def check_rate(path: str | Path, rate: float, field: str = "rate") -> float:
    """Refuse non-finite or absurd sampling rates (outside MIN_RATE_HZ..MAX_RATE_HZ)."""
    if not (isinstance(rate, (int, float, np.floating)) and math.isfinite(rate)
            and MIN_RATE_HZ <= rate <= MAX_RATE_HZ):
        raise InputError(path, f"sampling rate {rate!r} Hz; expected {MIN_RATE_HZ} to {MAX_RATE_HZ} Hz", field=field)
    return float(rate)


def rate_from_time(path: str | Path, t: np.ndarray, field: str = "time", rel_tol: float = 0.02) -> float:
    """Sampling rate (Hz) of a uniformly sampled, strictly increasing time column (s).

    Steps may deviate from the mean step by ``rel_tol`` (relative) — file times are often rounded.
    """
    t = np.asarray(t, dtype=float)
    if t.size < 2:
        raise InputError(path, f"{t.size} samples; expected at least 2 to know the rate", field=field)
    if not np.all(np.isfinite(t)):
        raise InputError(path, "time column has missing values; expected finite times", field=field)
    dt = np.diff(t)
    if np.any(dt <= 0):
        k = int(np.flatnonzero(dt <= 0)[0])
        raise InputError(path, f"time is not strictly increasing at sample {k + 1} ({t[k]} -> {t[k + 1]}); "
                         "expected increasing times", field=field)
    mean_dt = (t[-1] - t[0]) / (t.size - 1)
    dev = np.max(np.abs(dt - mean_dt))
    if dev > rel_tol * mean_dt + 1e-9:
        raise InputError(path, f"time steps vary from {dt.min():.6g} to {dt.max():.6g} s; expected uniform "
                         "sampling", field=field)
    return check_rate(path, 1.0 / mean_dt, field=field)


def cop_from_moment(force: np.ndarray, moment_y: np.ndarray, threshold: float = COP_THRESHOLD_N) -> np.ndarray:
    """Centre of pressure on the floor z = 0 from the sagittal moment about the lab origin.

    Parameters
    ----------
    force
        (n, 3) N, force on the body, gaitlab lab frame.
    moment_y
        (n,) N·m, moment of the ground reaction about the lab Y axis (left) through the origin.
    threshold
        N, COP is NaN where ``|Fz| < threshold``.

    Returns
    -------
    (n, 3) m, COP ``(x, 0, 0)`` with ``My = z Fx - x Fz = -x Fz`` at z = 0.
    """
    fz = force[:, 2]
    cop = np.zeros_like(force)
    loaded = np.abs(fz) >= threshold
    with np.errstate(divide="ignore", invalid="ignore"):
        cop[:, 0] = np.where(loaded, -moment_y / fz, np.nan)
    cop[~loaded] = np.nan
    return cop


def _data_lines(text: str, skip: int = 0, comment: str | None = None) -> list[tuple[int, str]]:
    """Non-blank lines after the first ``skip`` lines, with 1-based numbers, comment lines dropped."""
    out = []
    for i, line in enumerate(text.splitlines()[skip:], start=skip + 1):
        s = line.strip()
        if not s or (comment and s.startswith(comment)):
            continue
        out.append((i, line))
    return out


def _mass_check(path: Path, mass: float | None) -> float | None:
    if mass is None:
        return None
    if not (math.isfinite(mass) and 1.0 <= mass <= 500.0):
        raise InputError(path, f"subject mass {mass!r} kg; expected 1 to 500 kg", field="mass")
    return float(mass)


def _sagittal(xy: np.ndarray) -> np.ndarray:
    """(n, 2) sagittal (x forward, y up) -> (n, 3) gaitlab (x, 0, y)."""
    return np.column_stack([xy[:, 0], np.zeros(xy.shape[0]), xy[:, 1]])


# ============================================================================ leg2d
def read_leg2d(path: str | Path, mass: float | None = LEG2D_SUBJECT_MASS_KG) -> Trial:
    """Read ``leg2d_rawdata.txt`` (van den Bogert's leg2d.m test input, GaitAnalysisToolKit).

    File: first line ``% TimeStamp RSHO.PosX ...`` (column names), then 16 whitespace-separated
    columns: time (s), x/y (m) of RSHO RGTRO RLEK RLM RHEE RMT5, FP2.ForX, FP2.ForY (N),
    FP2.MomZ (N·m).  Frame: X forward, Y up (Z to the right); 100 Hz treadmill walking.

    Parameters
    ----------
    path
        The text file.
    mass
        Subject mass (kg) stored in ``trial.subject.mass``; default :data:`LEG2D_SUBJECT_MASS_KG`.

    Returns
    -------
    Trial
        ``markers``: the 6 markers, (n, 3) m, gaitlab frame ``(x, 0, y)``, NaN where missing.
        ``force_plates[0]`` (``name="FP2"``, at the point rate): ``force`` (n, 3) N, the load on the
        foot (leg2d.m applies ForX/ForY to the foot), ``(ForX, 0, ForY)``; ``cop`` (n, 3) m on the
        floor y = 0, ``x = MomZ / ForY`` — leg2d.m treats MomZ as the moment of the load about
        the lab origin, so ``MomZ = x_cop·ForY - y_cop·ForX`` with ``y_cop = 0``; NaN where
        ``|ForY| < 20 N``; ``free_moment`` zeros (a sagittal recording carries none: the whole
        sagittal moment is represented by COP × force).
        ``analogs``: the three raw plate channels as in the file (file frame), units in
        ``analog_units``.  ``start_time`` is the first time stamp (7.00 s).
    """
    p = Path(path)
    text = read_text(p)
    lines = text.splitlines()
    first = next((ln for ln in lines if ln.strip()), "")
    if not first.lstrip().startswith("%"):
        raise InputError(p, "first line must be the '% TimeStamp RSHO.PosX ...' header", field="header")
    names = first.lstrip()[1:].split()
    expected = ["TimeStamp"] + [f"{m}.Pos{a}" for m in LEG2D_MARKERS for a in "XY"] + list(LEG2D_FP_COLUMNS)
    if names != expected:
        missing = [n for n in expected if n not in names]
        raise InputError(p, f"header columns {names[:20]}; expected {expected}"
                         + (f" (missing {missing})" if missing else ""), field="header")
    rows = [(i, split_row(ln, None)) for i, ln in _data_lines(text, comment="%")]
    data = parse_numeric(p, rows, expected, min_rows=2)
    require_finite_columns(p, data, expected)
    t = data[:, 0]
    rate = rate_from_time(p, t, field="TimeStamp")
    markers = {m: _sagittal(data[:, 1 + 2 * k: 3 + 2 * k]) for k, m in enumerate(LEG2D_MARKERS)}
    fx, fy, mz = data[:, 13], data[:, 14], data[:, 15]
    if np.isnan(data[:, 13:16]).any():
        raise InputError(p, "force plate channels have missing values; expected complete FP2 data",
                         field="FP2")
    force = np.column_stack([fx, np.zeros_like(fx), fy])
    # moment about the gaitlab Y (left) axis = - moment about the file's Z (right) axis
    cop = cop_from_moment(force, -mz)
    plate = ForcePlate(force=force, cop=cop, free_moment=np.zeros_like(force),
                       corners=np.full((4, 3), np.nan), rate=rate, name="FP2")
    notes = [
        "sagittal 2-D data: markers (x, 0, y); Y (mediolateral) set to 0",
        "FP2 force is the load applied to the foot (as leg2d.m uses it)",
        "COP x = MomZ/ForY on the floor y=0 (MomZ = moment about the lab origin, as in leg2d.m); "
        f"NaN where |ForY| < {COP_THRESHOLD_N} N",
        "free moment not recorded in 2-D data: zeros",
    ]
    return Trial(
        point_rate=rate, markers=markers, analog_rate=rate,
        analogs={c: data[:, 13 + k].copy() for k, c in enumerate(LEG2D_FP_COLUMNS)},
        analog_units={"FP2.ForX": "N", "FP2.ForY": "N", "FP2.MomZ": "N.m"},
        force_plates=[plate], subject=Subject(mass=_mass_check(p, mass), name="leg2d subject 7"),
        lab_rotation=R_YUP_XFWD.copy(), start_time=float(t[0]),
        provenance=make_provenance(p, "gaitlab.io.tables.read_leg2d", "leg2d", notes),
    )


def read_leg2d_reference(path: str | Path, time: np.ndarray | None = None) -> pd.DataFrame:
    """Read leg2d's reference results: ``leg2d_refresults.mat`` or ``leg2d_refresults_DERIVED.csv``.

    Parameters
    ----------
    path
        ``.mat`` (MATLAB v5, variable ``refresults``, 301 × 15) or the derived ``.csv`` (``time_s``
        plus the 15 named columns).
    time
        Optional (n,) s, time of each row (the .mat holds none; the rows match leg2d_rawdata.txt).

    Returns
    -------
    pandas.DataFrame
        Columns :data:`LEG2D_REFERENCE_COLUMNS` (plus ``time_s`` when known): joint angles (rad),
        angular velocities (rad/s), joint moments (N·m/kg), proximal joint forces Fx, Fy (N/kg,
        X forward, Y up; force on the segment at its proximal joint).  **Sign convention is
        leg2d.m's: hip flexion, knee flexion, ankle plantarflexion positive, for angles and
        moments** (not gaitlab's ankle-dorsiflexion-positive / extensor-moment-positive).
        Angles are segment-relative (not zeroed to anatomical neutral).  ``df.attrs["units"]``
        maps each column to its unit; ``df.attrs["sign_convention"]`` states the convention.
    """
    p = Path(path)
    cols = list(LEG2D_REFERENCE_COLUMNS)
    if p.suffix.lower() == ".mat":
        if not p.is_file() or p.stat().st_size == 0:
            raise InputError(p, "missing or empty .mat file")
        if p.stat().st_size > MAX_TEXT_BYTES:
            raise InputError(p, "file too large for a leg2d reference result")
        import scipy.io

        try:
            mat = scipy.io.loadmat(p)
        except Exception as exc:  # scipy raises ValueError/TypeError/MatReadError on corrupt files
            raise InputError(p, f"not a readable MATLAB .mat file ({type(exc).__name__}: {exc})") from None
        if "refresults" not in mat:
            raise InputError(p, f"variables {sorted(k for k in mat if not k.startswith('__'))}; expected "
                             "'refresults'", field="refresults")
        arr = np.asarray(mat["refresults"])
        if arr.ndim != 2 or arr.shape[1] != len(cols) or not np.issubdtype(arr.dtype, np.number):
            raise InputError(p, f"refresults has shape {arr.shape}; expected (n, {len(cols)}) numbers",
                             field="refresults")
        df = pd.DataFrame(arr.astype(float), columns=cols)
        if time is not None:
            time = np.asarray(time, dtype=float)
            if time.shape != (len(df),):
                raise InputError(p, f"time has {time.shape} samples; expected ({len(df)},)", field="time")
            df.insert(0, "time_s", time)
    else:
        text = read_text(p)
        lines = _data_lines(text)
        header = split_row(lines[0][1], ",")
        expected = ["time_s"] + cols
        if header != expected:
            raise InputError(p, f"header {header}; expected {expected}", field="header")
        rows = [(i, split_row(ln, ",")) for i, ln in lines[1:]]
        data = parse_numeric(p, rows, expected, min_rows=2)
        df = pd.DataFrame(data, columns=expected)
    require_finite_columns(p, df.to_numpy(), list(df.columns))
    units = {c: ("s" if c == "time_s" else "rad" if c.endswith("_rad") else "rad/s" if c.endswith("_rad_s")
                 else "N.m/kg" if c.endswith("_Nm_kg") else "N/kg") for c in df.columns}
    df.attrs["units"] = units
    df.attrs["sign_convention"] = ("leg2d.m: hip flexion, knee flexion, ankle plantarflexion positive "
                                   "(angles and moments)")
    df.attrs["source"] = str(p)
    return df


# ============================================================================ Winter
def read_winter(path: str | Path, mass: float | None = None) -> Trial:
    """Read Winter's raw sagittal marker tables: ``WinterTableA1.txt`` (cm) or ``wn35b.txt`` (m).

    ``WinterTableA1.txt``: 2 header lines (quoted labels ``'FRAME' 'TIME' 'RIB CAGE' ...``; axis
    row ``'N' 'S' 'X' 'Y' ...``), then frame, time (s, rounded to ms), x/y (cm) of 8 markers.
    ``wn35b.txt``: 3 header lines (labels, ``"Mark01 X"`` ..., a units row saying ``cm``) then
    time (s) and x/y of 8 markers — **the values are metres despite the units row**: the units
    are decided from the magnitude of the hip height (a standing adult's hip is 0.7-1.1 m) and
    a note is recorded when the header disagrees.

    Frame: X forward, Y up; right-side markers.  The sampling interval is Winter's
    :data:`WINTER_DT_S` (0.0143 s, 69.9 Hz); the time column is checked against it.

    Returns
    -------
    Trial
        ``markers`` :data:`WINTER_MARKERS` (in file order: rib cage/shoulder, hip, knee,
        fibula/tibial epicondyle, ankle, heel, MT5/ball, toe), (n, 3) m, gaitlab frame
        ``(x, 0, y)``.  No force plates.  ``subject.mass`` is ``mass`` if given.
    """
    p = Path(path)
    text = read_text(p)
    lines = _data_lines(text)
    if len(lines) < 4:
        raise InputError(p, "fewer than 4 non-blank lines; expected a Winter header and data", field="data")
    notes: list[str] = []
    first = lines[0][1].strip()
    if first.startswith("'FRAME'"):
        fmt, nhead, header_units = "winter_table_a1", 2, "cm"
        cols = ["FRAME", "TIME"] + [f"{m}.{a}" for m in WINTER_MARKERS for a in "XY"]
        tcol = 1
    elif first.lower().startswith("wn"):
        fmt, nhead = "winter_wn", 3
        unit_cells = lines[2][1].split()
        if len(unit_cells) != 17 or unit_cells[0] != "s":
            raise InputError(p, f"units row {unit_cells[:5]}...; expected 's' then 16 length units", field="units")
        header_units = unit_cells[1]
        cols = ["Time"] + [f"{m}.{a}" for m in WINTER_MARKERS for a in "XY"]
        tcol = 0
    else:
        raise InputError(p, f"first line {first[:40]!r}; expected Winter Table A.1 ('FRAME' 'TIME' ...) or a "
                         "wn*.txt header", field="header")
    rows = [(i, split_row(ln, None)) for i, ln in lines[nhead:]]
    data = parse_numeric(p, rows, cols, min_rows=2)
    require_finite_columns(p, data, cols)
    if np.isnan(data).any():
        raise InputError(p, "missing values; expected a complete table", field="data")
    t = data[:, tcol]
    rate_from_time(p, t, field=cols[tcol], rel_tol=0.1)  # validates monotonic, near-uniform times
    span = (len(t) - 1) * WINTER_DT_S
    if abs((t[-1] - t[0]) - span) > 0.005 * span + 0.002:
        raise InputError(p, f"time spans {t[-1] - t[0]:.4f} s over {len(t)} frames; expected "
                         f"{span:.4f} s at dt = {WINTER_DT_S} s", field=cols[tcol])
    xy = data[:, tcol + 1:]
    hip_height = float(np.median(xy[:, 3]))
    if 0.5 <= hip_height <= 1.5:
        scale, unit = 1.0, "m"
    elif 50.0 <= hip_height <= 150.0:
        scale, unit = 0.01, "cm"
    elif 500.0 <= hip_height <= 1500.0:
        scale, unit = 0.001, "mm"
    else:
        raise InputError(p, f"hip height {hip_height:g} in file units is implausible in m, cm or mm",
                         field="RHIP.Y")
    if unit != header_units:
        notes.append(f"header says {header_units} but values are {unit} (median hip height {hip_height:g}); "
                     f"read as {unit}")
    notes.append(f"values in {unit}" + ("" if unit == "m" else ", converted to m")
                 + f"; dt = {WINTER_DT_S} s (Winter 2009 Appendix A)")
    notes.append("sagittal 2-D data: markers (x, 0, y); Y (mediolateral) set to 0")
    xy = xy * scale
    markers = {m: _sagittal(xy[:, 2 * k: 2 * k + 2]) for k, m in enumerate(WINTER_MARKERS)}
    return Trial(point_rate=1.0 / WINTER_DT_S, markers=markers, subject=Subject(mass=_mass_check(p, mass)),
                 lab_rotation=R_YUP_XFWD.copy(), start_time=float(t[0]),
                 provenance=make_provenance(p, "gaitlab.io.tables.read_winter", fmt, notes))
