"""The report stage's ``results.json`` as a typed result (``$defs/report`` of ``docs/results.schema.json``)."""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

from gaitlab.results import OMIT, StageResult


@dataclasses.dataclass(kw_only=True)
class ReportResult(StageResult):
    """The report stage's results.json: the HTML file it wrote over the earlier stages.

    Parameters
    ----------
    stages
        The stage names the report covers, in pipeline order.
    report_
        File name of the HTML report in the stage folder.
    checks_, warnings_, figures_
        As every stage (:class:`gaitlab.results.StageResult`; the report checks nothing itself).
    tables_
        Not written by the report (:data:`gaitlab.results.OMIT`); the schema allows it.
    """

    kind: ClassVar[str] = "report"
    stages: list[str]
    report_: str
    tables_: list[dict[str, Any]] = OMIT


__all__ = ["ReportResult"]
