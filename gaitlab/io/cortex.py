"""Motion Analysis Cortex exports: ``.trc`` markers + ``.forces`` force plates (``bmc/walk1.*``).

The ``.forces`` file is INI-like::

    [Force Data]
    NumberOfForcePlates=7
    SampleRate=450.000000
    NumberOfSamples=1092
    #Sample  FX1 FY1 FZ1 X1 Y1 Z1 MZ1  FX2 ...
    1        0.00 ...

Per plate: force FX FY FZ (N, lab frame, the reaction on the body: FY > 0 in stance), centre of
pressure X Y Z (mm, lab frame) and MZ, the free moment about the vertical (N·mm).  Both files
share Cortex's lab frame (Y up, X forward); markers and forces go through the same rotation,
recorded in ``Trial.lab_rotation``.

Gotcha measured on ``walk1.trc``: every right-side marker (R.ASIS, R.Knee lateral, R.MT5 ...)
lies at -Z of its left partner while the subject walks +X, i.e. the file's frame is mirrored
(left-handed) with respect to its labels.  :func:`gaitlab.io.opensim.read_trc` detects this and
negates Y so that labels and sides agree; the reflection (determinant -1) is recorded in
``lab_rotation`` and the forces are mirrored the same way (the free moment, a pseudovector, also
changes sign: ``tau_gaitlab = det(R) R tau_file``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gaitlab.errors import InputError
from gaitlab.events import CONTACT_THRESHOLD_N
from gaitlab.io.opensim import read_trc
from gaitlab.io.tables import (
    check_rate,
    parse_numeric,
    read_text,
    require_finite_columns,
    split_row,
)
from gaitlab.trial import ForcePlate, Trial

_PLATE_FIELDS = ("FX", "FY", "FZ", "X", "Y", "Z", "MZ")
#: Largest number of plates accepted in a .forces header.
MAX_PLATES = 64


def read_forces(path: str | Path) -> tuple[float, np.ndarray]:
    """Parse a Cortex ``.forces`` file.

    Returns
    -------
    (rate, data)
        ``rate`` Hz (``SampleRate``); ``data`` (n_samples, n_plates, 7) in the file's frame and
        units: FX FY FZ (N), X Y Z (mm), MZ (N·mm).
    """
    p = Path(path)
    lines = read_text(p).splitlines()
    nonblank = [(i + 1, ln.strip()) for i, ln in enumerate(lines) if ln.strip()]
    if not nonblank or nonblank[0][1] != "[Force Data]":
        raise InputError(p, f"first line {nonblank[0][1][:30] if nonblank else ''!r}; expected '[Force Data]'",
                         field="header")
    meta: dict[str, str] = {}
    k = 1
    while k < len(nonblank) and "=" in nonblank[k][1] and not nonblank[k][1].startswith("#"):
        key, val = nonblank[k][1].split("=", 1)
        meta[key.strip()] = val.strip()
        k += 1
    for key in ("NumberOfForcePlates", "SampleRate", "NumberOfSamples"):
        if key not in meta:
            raise InputError(p, f"missing from the [Force Data] header (found {sorted(meta)})", field=key)
    try:
        n_plates = int(meta["NumberOfForcePlates"])
        rate = float(meta["SampleRate"])
        n_samples = int(meta["NumberOfSamples"])
    except ValueError:
        raise InputError(p, f"header values {meta}; expected integers and a rate", field="header") from None
    rate = check_rate(p, rate, field="SampleRate")
    if not 1 <= n_plates <= MAX_PLATES:
        raise InputError(p, f"{n_plates} plates; expected 1 to {MAX_PLATES}", field="NumberOfForcePlates")
    if k >= len(nonblank) or not nonblank[k][1].startswith("#Sample"):
        raise InputError(p, "no '#Sample FX1 FY1 ...' column line after the header", field="header")
    labels = split_row(nonblank[k][1], "\t" if "\t" in nonblank[k][1] else None)
    while labels and labels[-1] == "":
        labels.pop()
    expected = ["#Sample"] + [f"{f}{j}" for j in range(1, n_plates + 1) for f in _PLATE_FIELDS]
    if labels != expected:
        missing = [c for c in expected if c not in labels]
        raise InputError(p, f"{len(labels) - 1} plate columns; expected {len(expected) - 1} "
                         f"(FX FY FZ X Y Z MZ per plate)" + (f", missing {missing[:6]}" if missing else ""),
                         field="columns")
    rows = [(i, split_row(ln, "\t" if "\t" in ln else None)) for i, ln in nonblank[k + 1:]]
    if len(rows) != n_samples:
        raise InputError(p, f"{len(rows)} data rows but NumberOfSamples = {n_samples}", field="NumberOfSamples")
    data = parse_numeric(p, rows, expected)
    require_finite_columns(p, data, expected)
    if np.isnan(data).any():
        j = int(np.flatnonzero(np.isnan(data).any(axis=0))[0])
        raise InputError(p, "missing values; expected complete force data", field=expected[j])
    if np.any(np.diff(data[:, 0]) != 1):
        raise InputError(p, "sample numbers are not consecutive", field="#Sample")
    return rate, data[:, 1:].reshape(len(data), n_plates, len(_PLATE_FIELDS))


def read_cortex(trc_path: str | Path, forces_path: str | Path | None = None,
                threshold: float = CONTACT_THRESHOLD_N) -> Trial:
    """Read a Cortex trial: markers from the ``.trc`` and, if present, plates from the ``.forces``.

    Parameters
    ----------
    trc_path
        Cortex TRC (mm, Y up); read with :func:`gaitlab.io.opensim.read_trc` (handedness fixed).
    forces_path
        The ``.forces`` file; default the TRC's sibling with suffix ``.forces`` when it exists.
    threshold
        N; COP NaN where |Fz| is below it.

    Returns
    -------
    Trial
        Markers (n, 3) m at the point rate (150 Hz for walk1); ``analog_rate`` the force rate
        (450 Hz); one ForcePlate per plate (``FP1`` ...), at the analog rate, in gaitlab's frame:
        ``force`` N on the body, ``cop`` m, ``free_moment`` (n, 3) N·m (vertical component only).
        The number of force samples must equal frames × analog_rate / point_rate.
    """
    tp = Path(trc_path)
    trial = read_trc(tp)
    fp_path = Path(forces_path) if forces_path is not None else tp.with_suffix(".forces")
    if forces_path is None and not fp_path.is_file():
        trial.provenance["format"] = "cortex"
        trial.provenance["notes"].append("no .forces file next to the .trc: markers only")
        return trial
    rate, data = read_forces(fp_path)
    ratio = rate / trial.point_rate
    expected = trial.n_frames * ratio
    if abs(data.shape[0] - expected) > max(ratio, 1.0):
        raise InputError(fp_path, f"{data.shape[0]} samples at {rate} Hz but the .trc has {trial.n_frames} frames at "
                         f"{trial.point_rate} Hz; expected {expected:.0f} samples (same capture)",
                         field="NumberOfSamples")
    R = np.asarray(trial.lab_rotation)
    det = float(np.sign(np.linalg.det(R)))
    plates = []
    unloaded = []
    for j in range(data.shape[1]):
        b = data[:, j, :]
        force = b[:, 0:3] @ R.T
        cop = b[:, 3:6] @ R.T * 1e-3
        cop[np.abs(force[:, 2]) < threshold] = np.nan
        tau_file = np.column_stack([np.zeros(len(b)), b[:, 6], np.zeros(len(b))]) * 1e-3
        free = det * (tau_file @ R.T)
        if not np.any(np.abs(force[:, 2]) >= threshold):
            unloaded.append(f"FP{j + 1}")
        plates.append(ForcePlate(force=force, cop=cop, free_moment=free, corners=np.full((4, 3), np.nan),
                                 rate=rate, name=f"FP{j + 1}"))
    notes = list(trial.provenance.get("notes", []))
    notes += [f"forces from {fp_path.name}: {len(plates)} plates at {rate} Hz; COP mm -> m, MZ N.mm -> N.m",
              f"COP NaN where |Fz| < {threshold} N",
              "MZ taken as the free moment about the file's vertical (+Y) axis"]
    if unloaded:
        notes.append(f"plates never loaded above {threshold} N: {', '.join(unloaded)}")
    prov = dict(trial.provenance, format="cortex", reader="gaitlab.io.cortex.read_cortex", notes=notes,
                forces_source=str(fp_path))
    return trial.with_(analog_rate=rate, force_plates=plates, provenance=prov)
