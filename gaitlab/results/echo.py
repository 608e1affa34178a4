"""The echo stage's ``results.json`` as a typed result (``$defs/echo`` of ``docs/results.schema.json``), that of
``gaitlab echo predict`` (``$defs/echo-predict``), and the summaries of one evaluation the stage and ``gaitlab echo``
print.

An *evaluation* is the dict of :func:`gaitlab.echo.evaluate_split` (RMSEs in deg, angles in rad) with the
stage's additions (``model``, ``bilateral``, ...).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, ClassVar

from gaitlab.results import OMIT, StageResult


def evaluation_summary(res: dict[str, Any]) -> dict[str, Any]:
    """The ``gaitlab echo evaluate --json`` object of one evaluation (RMSE deg, % of range, baselines, counts).

    Parameters
    ----------
    res
        An evaluation (``rmse_deg``, ``rmse_pct_range``, ``phase_shift_rmse_deg``, ``ridge_rmse_deg``,
        ``n_train``, ``n_test``, ``model``).
    """
    return {"rmse_deg": res["rmse_deg"], "rmse_pct_range": res["rmse_pct_range"],
            "baselines": {"phase_shift_rmse_deg": res["phase_shift_rmse_deg"],
                          "ridge_rmse_deg": res["ridge_rmse_deg"]},
            "n_train": res["n_train"], "n_test": res["n_test"], "rate": res["model"].config.rate}


def recording_row(res: dict[str, Any], role: str) -> dict[str, Any]:
    """One row of ``echo_recordings.csv`` / results.json ``recordings``: a recording's RMSEs (deg).

    Parameters
    ----------
    res
        The recording's evaluation (with ``bilateral``).
    role
        How it was scored (``test``, ``early-stopping part``, ``unseen, whole``).
    """
    return {"recording": Path(str(res["bilateral"].source)).stem, "role": role, "n_test": res["n_test"],
            "range_deg": res["range_deg"], "ann_rmse_deg": res["rmse_deg"],
            "phase_shift_rmse_deg": res["phase_shift_rmse_deg"], "ridge_rmse_deg": res["ridge_rmse_deg"]}


@dataclasses.dataclass(kw_only=True)
class EchoScores(StageResult):
    """What the echo stage and ``gaitlab echo predict`` both report: the recording and the scores of one evaluation
    (:func:`evaluation_summary`).  The base of :class:`EchoResult` and :class:`EchoPredictResult`; no results.json
    is only this.

    Parameters
    ----------
    input
        The (first) recording evaluated.
    rmse_deg_, rmse_pct_range_, baselines_, n_train_, n_test_, rate_
        :func:`evaluation_summary` of it (deg, % of its range, training / scored windows, Hz).
    checks_, warnings_, figures_, tables_
        As every stage (:class:`gaitlab.results.StageResult`).
    """

    input: str
    rmse_deg_: float
    rmse_pct_range_: float
    baselines_: dict[str, float]
    n_train_: int
    n_test_: int
    rate_: float


@dataclasses.dataclass(kw_only=True)
class EchoResult(EchoScores):
    """The echo stage's results.json; fields ending in ``_`` are computed, the others are what it was asked.

    Parameters
    ----------
    input
        The first recording (the one the test figures show).
    config
        :meth:`gaitlab.echo.EchoConfig.to_dict` (the estimator's settings).
    principal_axes
        Functional flexion axes used for Xsens input.
    input_kind_, input_sha256_
        The first recording's kind (``opensim``, ``xsens`` ...) and sha256.
    rmse_deg_, rmse_pct_range_, baselines_, n_train_, n_test_, rate_
        :func:`evaluation_summary` of the first recording (deg, % of its range, windows, Hz).
    range_deg_, period_s_
        Its angle range (deg) and stride period (s).
    ridge_alpha_, best_epoch_, n_epochs_
        The ridge baseline's penalty; the kept and the last epoch of training.
    stiffness_
        Linear stiffness map of the command: ``{"gain", "offset", "unit"}`` (N·m/rad).
    model_
        The model files: ``{"npz", "json"}``.
    notes_
        The reader's notes on the first recording.
    baseline_checks_
        ANN against each baseline (:func:`gaitlab.echo.baseline_checks`).
    window_sweep_, learning_curve_
        :func:`gaitlab.echo.window_sweep` (empty dict when skipped) and the learning curve's rows (when run).
    recordings_, pooled_, unseen_pooled_
        Several recordings: :func:`recording_row` of each, :func:`gaitlab.echo.pooled_scores` of the training
        recordings and of the unseen ones.
    checks_, warnings_, figures_, tables_
        As every stage (:class:`gaitlab.results.StageResult`).
    """

    kind: ClassVar[str] = "echo"
    config: dict[str, Any]
    principal_axes: bool
    input_kind_: str
    input_sha256_: str
    range_deg_: float
    period_s_: float | None
    ridge_alpha_: float
    best_epoch_: int
    n_epochs_: int
    stiffness_: dict[str, Any]
    model_: dict[str, str]
    notes_: list[str]
    baseline_checks_: list[dict[str, Any]]
    window_sweep_: dict[str, Any]
    recordings_: list[dict[str, Any]] = OMIT
    pooled_: dict[str, Any] = OMIT
    unseen_pooled_: dict[str, Any] = OMIT
    learning_curve_: list[dict[str, Any]] = OMIT


@dataclasses.dataclass(kw_only=True)
class EchoPredictResult(EchoScores):
    """``gaitlab echo predict``'s results.json (``$defs/echo-predict``): a saved model applied to a whole recording.

    Not an :class:`EchoResult`: nothing is trained, so there is no configuration, model file, stiffness map or
    training summary to report, only the scores of the estimate.

    Parameters
    ----------
    input
        The recording the model was applied to.
    same_recording_
        The recording is the one the model was trained on (its sha256 and length match).
    rmse_deg_, rmse_pct_range_, baselines_, n_train_, n_test_, rate_
        :func:`evaluation_summary` of the whole recording (deg, % of its range, windows, Hz; ``n_train_`` is 0:
        nothing is fitted).
    checks_, warnings_, figures_, tables_
        As every stage (:class:`gaitlab.results.StageResult`; no published value applies: ``checks_`` is empty).
    """

    kind: ClassVar[str] = "echo-predict"
    same_recording_: bool


__all__ = ["EchoPredictResult", "EchoResult", "EchoScores", "evaluation_summary", "recording_row"]
