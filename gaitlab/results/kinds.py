"""Every stage kind's result class (``gaitlab.pipeline.STAGE_ORDER``, and ``gaitlab echo predict``'s), and
reading a stage folder's ``results.json`` through it.

Numeric-free like every module of :mod:`gaitlab.results`: the pipeline reads each stage's results through
:func:`read_result` on a cached rerun, which imports no numpy / scipy
(``tests/test_pipeline.py::test_cached_rerun_imports_no_numerics``).
"""

from __future__ import annotations

import os

from gaitlab.errors import InputError
from gaitlab.results import StageResult
from gaitlab.results.echo import EchoPredictResult, EchoResult
from gaitlab.results.id import IDResult
from gaitlab.results.ingest import IngestResult
from gaitlab.results.phases import PhasesResult
from gaitlab.results.prosthesis import ProsthesisResult
from gaitlab.results.report import ReportResult
from gaitlab.results.stability import StabilityResult
from gaitlab.results.stiffness import StiffnessResult

#: Stage kind (``$defs`` entry of the schema) -> its result class; ``echo-predict`` is ``gaitlab echo predict``'s
#: (a command, not a pipeline stage).
RESULT_CLASSES: dict[str, type[StageResult]] = {
    cls.kind: cls for cls in (IngestResult, IDResult, PhasesResult, StiffnessResult, EchoResult, EchoPredictResult,
                              ProsthesisResult, StabilityResult, ReportResult)}


def result_class(kind: str) -> type[StageResult] | None:
    """The result class of a stage kind (None for a kind gaitlab does not know).

    Parameters
    ----------
    kind
        A stage kind (``ingest``, ``id`` ...).
    """
    return RESULT_CLASSES.get(kind)


def read_result(kind: str, path: str | os.PathLike) -> StageResult:
    """A stage's ``results.json`` read and validated as its kind's result.

    Parameters
    ----------
    kind
        The stage kind that wrote it.
    path
        The results.json.

    Raises
    ------
    InputError
        Naming ``path``: unreadable, not JSON, not matching ``$defs/<kind>`` of ``docs/results.schema.json``,
        or a kind with no result class.
    """
    cls = result_class(kind)
    if cls is None:
        raise InputError(path, f"stage kind {kind!r} has no result class; expected one of {sorted(RESULT_CLASSES)}")
    return cls.read(path)


__all__ = ["RESULT_CLASSES", "read_result", "result_class"]
