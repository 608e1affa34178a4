"""The stability stage's results: :class:`StabilityResult` (results.json, ``docs/results.schema.json``
``$defs/stability``) and the :class:`Section` each analysis (Lyapunov, MoS) contributes to it."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

from gaitlab.results import OMIT, StageResult


@dataclass(kw_only=True)
class StabilityResult(StageResult):
    """The stage's results.json (``docs/results.schema.json`` ``$defs/stability``); fields ending in ``_`` are
    computed, the others are what the stage was asked.

    Parameters
    ----------
    input
        The analysed recording, trial folder or table.
    analysis
        ``lyapunov``, ``mos`` or ``both``.
    parameters
        ``{"events", "figures", "lyapunov": LyapunovConfig.to_json(), "mos": MoSConfig.to_json()}``.
    lyapunov_
        Per signal: method, delay, dim, λ_S / λ_L mean and SD (⟨ln d⟩ per stride), windows, AMI, FNN.
    lyapunov_parameters_
        What the analysis used: strides, windows, fits, side, heel-strike source, normalisation.
    stride_variability_
        Stride-interval mean / CV (s), DFA and sample entropy with >= 100 strides.
    sensitivity_
        Rows of :func:`gaitlab.stability.analysis.sensitivity` (with ``--sensitivity``).
    mos_
        Per side: MoS_ML / MoS_AP mean, SD, n (m), pendulum length l (m), markers used.
    mos_parameters_
        Filter, g, step definition, heel-strike source.
    checks_, warnings_, figures_, tables_
        As every stage (:class:`gaitlab.results.StageResult`).
    """

    kind: ClassVar[str] = "stability"
    input: str
    analysis: str
    #: The settings objects (``{"lyapunov": LyapunovConfig.to_json(), "mos": ...}``).  The schema's key
    #: ``parameters`` shadows :meth:`StageResult.parameters` on this class (not used for this stage).
    parameters: dict[str, Any]  # type: ignore[assignment]
    lyapunov_: dict[str, Any] = OMIT
    lyapunov_parameters_: dict[str, Any] = OMIT
    stride_variability_: dict[str, Any] = OMIT
    sensitivity_: list[dict[str, Any]] = OMIT
    mos_: dict[str, Any] = OMIT
    mos_parameters_: dict[str, Any] = OMIT

    @classmethod
    def from_sections(cls, sections: list[Section], **fields: Any) -> StabilityResult:
        """The result of the analyses' sections (in order) plus ``fields`` (``input``, ``analysis``,
        ``parameters``).

        Checks, tables and figures are concatenated; a warning two sections give (Lyapunov and MoS read
        the same heel strikes) is said once; the other keys are each section's own.

        Parameters
        ----------
        sections
            What each analysis produced.
        fields
            The parameter fields, by name.
        """
        merged: dict[str, Any] = {"checks_": [], "warnings_": [], "tables_": [], "figures_": []}
        for sec in sections:
            for k, v in sec.fields().items():
                if k == "warnings_":
                    merged[k] = merged[k] + [w for w in v if w not in merged[k]]
                else:
                    merged[k] = merged[k] + v if k in ("checks_", "tables_", "figures_") else v
        return cls(**merged, **fields)


@dataclass
class Section:
    """The part of results.json one analysis produces: its keys, and its checks, warnings, tables and figures.

    Attributes
    ----------
    values
        results.json keys without the trailing ``_`` (``lyapunov``, ``mos_parameters``, ...).
    checks, warnings, tables, figures
        As every stage (:class:`gaitlab.results.StageResult`).
    """

    values: dict[str, Any] = field(default_factory=dict)
    checks: list[dict] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    tables: list[dict] = field(default_factory=list)
    figures: list[dict] = field(default_factory=list)

    def fields(self) -> dict[str, Any]:
        """This section as :class:`StabilityResult` keyword arguments."""
        out: dict[str, Any] = {f"{k}_": v for k, v in self.values.items()}
        for k in ("checks", "warnings", "tables", "figures"):
            out[f"{k}_"] = getattr(self, k)
        return out
