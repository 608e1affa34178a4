"""The echo estimator of the AVSPA human-machine integration scenario (AVSPA §III.C.2.2, §IV.E).

The scenario drives a right prosthesis from the left ankle-foot angle of a bilateral IMU walk
(:class:`gaitlab.prosthesis.gait_input.BilateralIMU`): an echo model (given, or trained here with the
paper's settings on the first :data:`gaitlab.echo.TRAIN_FRACTION` of the walk) estimates the right angle.
Angles: ankle-foot angle, rad, dorsiflexion +; times s.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from gaitlab import echo
from gaitlab.errors import InputError
from gaitlab.io.echo_model import load_model
from gaitlab.signal import resample_rate

#: The fewest training windows the scenario trains an echo estimator on.
MIN_TRAINING_WINDOWS = 200


@dataclass
class HMIEstimator:
    """The scenario's estimator and the walk at its rate.

    Parameters
    ----------
    model
        The echo model (:class:`gaitlab.echo.EchoMLP`).
    rate
        Its rate, Hz.
    time, left, right
        ``(n,)`` time (s) and both ankle-foot angles (rad) resampled to ``rate``.
    n_train
        Samples of the walk the model trained on (the first); 0 when it trained elsewhere.
    trained_here
        The model was trained on this walk.
    """

    model: Any
    rate: float
    time: np.ndarray
    left: np.ndarray
    right: np.ndarray
    n_train: int
    trained_here: bool


def hmi_estimator(bil: Any, echo_model: str | os.PathLike | None,
                  train_fraction: float = echo.TRAIN_FRACTION) -> HMIEstimator:
    """The echo model of the scenario: ``echo_model`` (left -> right) loaded, or one trained on ``bil``.

    Parameters
    ----------
    bil
        The bilateral IMU walk (:func:`gaitlab.prosthesis.gait_input.load_bilateral_imu`).
    echo_model
        A model written by ``gaitlab echo train`` (input side left); None trains one with the AVSPA preset
        on the first ``train_fraction`` of the walk.
    train_fraction
        Chronological training part of the walk when a model is trained here.
    """
    if echo_model is not None:
        model, _, meta = load_model(echo_model)
        rate = model.config.rate
        if model.config.input_side != "left":
            raise InputError(echo_model, f"echo model input side {model.config.input_side!r}; expected 'left' "
                             "(the AVSPA demonstration drives a right prosthesis)", field="input_side")
        tr = meta.get("training", {})
        trained_here = tr.get("source") == bil.source
        n_train = int(tr["n_train_samples"]) if trained_here else 0
    else:
        model, rate, trained_here = None, echo.RATE_AVSPA, True
    left = resample_rate(bil.left, bil.rate, rate, "cubic")
    right = resample_rate(bil.right, bil.rate, rate, "cubic")
    t = bil.time[0] + np.arange(left.size) / rate
    if model is None:
        cfg = echo.preset("avspa", rate=rate, input_side="left")  # the paper's configuration
        n_train = int(np.floor(train_fraction * left.size))
        x_tr, y_tr, _ = echo.make_windows(left, right, cfg.window, 0, 0, n_train)
        assert y_tr is not None  # make_windows returns the targets when it is given a target signal
        if x_tr.shape[0] < MIN_TRAINING_WINDOWS:
            raise InputError(bil.source, f"{x_tr.shape[0]} training windows; expected a longer walk", field="time")
        with echo.single_thread_blas():
            model = echo.EchoMLP(cfg).fit(x_tr, y_tr)
    return HMIEstimator(model, rate, t, left, right, n_train, trained_here)


def stance_mask(t: np.ndarray, strides: Sequence[Sequence[float]]) -> np.ndarray:
    """``(n,)`` bool: ``t`` within a stance (HS <= t < TO) of one of ``strides``.

    Parameters
    ----------
    t
        ``(n,)`` times, s.
    strides
        ``(HS, TO, ...)`` per stride, s.
    """
    stance = np.zeros(t.size, bool)
    for hs, to, *_ in strides:
        stance |= (t >= hs) & (t < to)
    return stance


__all__ = ["MIN_TRAINING_WINDOWS", "HMIEstimator", "hmi_estimator", "stance_mask"]
