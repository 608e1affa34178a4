"""The recordings an echo model trains on: which files, both ankle-foot angles resampled, the training record.

:func:`recording_paths` names the recordings of an input (a path, a list, or a directory of OpenSim
``.mot`` / ``.sto`` files); :func:`resampled` / :func:`angle_pairs` give their angles (ankle-foot angle,
rad, dorsiflexion +) at the model's rate; :func:`training_record` is what ``echo_model.json`` keeps of
each (so a later evaluation knows which samples trained).  Loading itself: :mod:`gaitlab.io.bilateral`.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from gaitlab.echo import EchoConfig
from gaitlab.errors import InputError
from gaitlab.io.bilateral import SIDES, Bilateral, is_opensim_storage
from gaitlab.signal import require_finite, resample_rate

#: The contralateral side.
OTHER = {"left": "right", "right": "left"}


def recording_paths(input: str | os.PathLike | list | tuple) -> list[Path]:  # noqa: A002
    """The recordings named by ``input``.

    Parameters
    ----------
    input
        A path, a list of paths, or a directory holding OpenSim ``.mot`` / ``.sto`` files (all of them,
        sorted; other files there are ignored).  A directory without them (Xsens exports) or a
        ``trial.json`` folder is one recording.
    """
    if isinstance(input, (list, tuple)):
        if not input:
            raise InputError(None, "no recordings; expected at least one input", field="input")
        return [Path(p) for p in input]
    p = Path(input)
    if p.is_dir() and not (p / "trial.json").is_file():
        files = sorted(f for f in p.iterdir() if f.is_file() and is_opensim_storage(f))
        if files:
            return files
    return [p]


def resampled(bil: Bilateral, rate: float) -> dict[str, np.ndarray]:
    """Both angles (rad) resampled to ``rate`` Hz (cubic), after checking they are finite.

    Parameters
    ----------
    bil
        The recording (:func:`gaitlab.io.bilateral.load_bilateral`).
    rate
        Target rate, Hz (the recording's own: returned unchanged).
    """
    out = {}
    for side in SIDES:
        a = bil.angle[side]
        require_finite(a, str(bil.source), f"{side} ankle angle")
        out[side] = a if abs(rate - bil.rate) < 1e-9 else resample_rate(a, bil.rate, rate, "cubic")
    return out


def angle_pairs(bils: list[Bilateral], cfg: EchoConfig) -> list[tuple[np.ndarray, np.ndarray]]:
    """(input side, contralateral side) angles of each recording at ``cfg.rate`` (rad).

    Parameters
    ----------
    bils
        The recordings.
    cfg
        The model's settings (``rate``, ``input_side``).
    """
    angs = [resampled(b, cfg.rate) for b in bils]
    return [(a[cfg.input_side], a[OTHER[cfg.input_side]]) for a in angs]


def training_record(bil: Bilateral, n: int, n_train: int, train_fraction: float, principal_axes: bool,
                    period_s: float) -> dict[str, Any]:
    """What the model file keeps of one training recording.

    Parameters
    ----------
    bil
        The recording.
    n, n_train
        Its samples at the model's rate, and how many of them (the first) trained.
    train_fraction
        The chronological training fraction asked for.
    principal_axes
        Whether functional flexion axes were used (Xsens input).
    period_s
        Its stride period, s.
    """
    return {"sha256": bil.sha256, "source": str(bil.source), "kind": bil.kind, "n": n, "n_train_samples": n_train,
            "train_fraction": train_fraction, "period_s": period_s, "principal_axes": bool(principal_axes)}


__all__ = ["OTHER", "angle_pairs", "recording_paths", "resampled", "training_record"]
