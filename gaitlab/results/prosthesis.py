"""The prosthesis stage's ``results.json`` as a typed result (``$defs/prosthesis`` of ``docs/results.schema.json``),
and the parts of it that summarise one model (AVSPA identification, SEA design)."""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

from gaitlab.results import OMIT, StageResult


@dataclasses.dataclass(kw_only=True)
class ProsthesisResult(StageResult):
    """The prosthesis stage's ``results.json`` (``$defs/prosthesis`` of ``docs/results.schema.json``).

    Parameters
    ----------
    input
        The gait the models ran on (a ``gaitlab id`` folder, the leg2d results CSV).
    side
        ``left`` / ``right``: the side read from the gait.
    mass_kg_
        Body mass (kg) of the gait; NaN (written null) when the input does not say.
    n_strides_, strides_
        Complete strides found (HS, FF, HO, TO, next HS, s).
    avspa_, sea_, admittance_
        Each model's results; :data:`gaitlab.results.OMIT` when the model did not run.
    checks_, warnings_, figures_, tables_
        As every stage (:class:`gaitlab.results.StageResult`).
    """

    kind: ClassVar[str] = "prosthesis"
    input: str
    side: str
    mass_kg_: float
    n_strides_: int
    strides_: list[dict[str, Any]] = dataclasses.field(default_factory=list)
    avspa_: dict[str, Any] = OMIT
    sea_: dict[str, Any] = OMIT
    admittance_: dict[str, Any] = OMIT


def identification_summary(idf: Any, paper: Any) -> dict[str, Any]:
    """The ``avspa.identified`` part of results.json: eq. 3's geometry (m), fit residuals (%), stiffness range.

    Parameters
    ----------
    idf
        :func:`gaitlab.prosthesis.avspa.identify_geometry` on the measured targets.
    paper
        The same on the paper's own model targets.
    """
    # imported here, not at module level: gaitlab.prosthesis.avspa imports numpy, and the pipeline's cached-rerun
    # path reads results through this module without importing numerics
    # (tests/test_pipeline.py::test_cached_rerun_imports_no_numerics)
    from gaitlab.prosthesis import avspa

    g = idf.geometry
    resid = {t.name: r for t, r in zip(idf.targets, idf.residual_pct, strict=True)}
    return {"a_m": g.a, "offset_m": g.offset, "rmse_pct": idf.rmse_pct, "residual_pct": resid,
            "paper_model_fit": {"a_m": paper.geometry.a, "offset_m": paper.geometry.offset,
                                "rmse_pct": paper.rmse_pct},
            "model_error_at_0mm_pct": {"cp": float(idf.residual_pct[0]), "cd": float(idf.residual_pct[2]),
                                       "published_cp": avspa.MODEL_ERROR_AT_0_PCT[0],
                                       "published_cd": avspa.MODEL_ERROR_AT_0_PCT[1]},
            "stiffness_range_Nm_rad": {s: [float(g.stiffness(avspa.ROLLER_TRAVEL_M, s)),
                                           float(g.stiffness(0.0, s))] for s in ("cp", "cd")}}


#: Keys of a :func:`gaitlab.prosthesis.sea.step_info` result kept in results.json.
STEP_KEYS = ("final", "overshoot_pct", "rise_s", "settling_s")
#: Keys of :func:`gaitlab.prosthesis.sea.demand_check` kept in results.json ``sea.drivetrain``.
DRIVETRAIN_KEYS = ("ratio", "rated_torque_Nm", "rated_speed_rad_s", "peak_torque_Nm", "no_load_speed_rad_s",
                   "meets_demand", "pass", "demand", "envelope_margin_Nm")


def sea_summary(poles: Any, bw: dict[str, float], steps: dict[str, dict[str, Any]], dt: dict[str, Any],
                params: Any, fsm: Any) -> dict[str, Any]:
    """The ``sea`` part of results.json.

    Parameters
    ----------
    poles
        The published plant's poles, rad/s.
    bw
        Closed-loop bandwidth of the ``pid`` and ``pd`` torque loops, Hz.
    steps
        :func:`gaitlab.prosthesis.sea.step_info` of the ``pid`` and ``pd`` loops, the rendered ``impedance``
        and the ``swing`` position loop.
    dt
        :func:`gaitlab.prosthesis.sea.demand_check` on the gait.
    params, fsm
        The state machine's parameters (:func:`gaitlab.prosthesis.sea.default_fsm_params`) and its simulation.
    """
    # imported here, not at module level: gaitlab.prosthesis.sea imports numpy / scipy, and the pipeline's
    # cached-rerun path reads results through this module without importing numerics
    # (tests/test_pipeline.py::test_cached_rerun_imports_no_numerics)
    from gaitlab.prosthesis import sea

    derived = sea.plant_from_components()
    return {"plant_poles": [float(x) for x in poles], "bandwidth_hz": bw,
            "overshoot_pct": {"pid": steps["pid"]["overshoot_pct"], "pd": steps["pd"]["overshoot_pct"]},
            "drivetrain": {k: dt[k] for k in DRIVETRAIN_KEYS},
            "plant_derived": {"num": derived[0], "den": derived[1], "poles": sea.poles(derived[1]),
                              "comparison": sea.plant_comparison()},
            "impedance_step": {k: steps["impedance"][k] for k in STEP_KEYS},
            "swing_p_step": {k: steps["swing"][k] for k in STEP_KEYS},
            "fsm": {"params": {"tau_th_Nm": params.tau_th, "t_sw_s": params.t_sw, "k_cp": params.k_cp,
                               "k_cd": params.k_cd, "delta_tau_Nm": params.delta_tau},
                    **fsm.metrics, "timeline": [{"state": s, "t": t} for s, t in fsm.sequence()]}}


__all__ = ["DRIVETRAIN_KEYS", "STEP_KEYS", "ProsthesisResult", "identification_summary", "sea_summary"]
