"""The phases stage's ``results.json`` as a typed result (``$defs/phases`` of ``docs/results.schema.json``)."""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

from gaitlab.results import OMIT, StageResult


@dataclasses.dataclass(kw_only=True)
class PhasesResult(StageResult):
    """The phases stage's results.json; fields ending in ``_`` are computed, the others are what it was asked.

    Parameters
    ----------
    checks_, warnings_, figures_, tables_
        As every stage (:class:`gaitlab.results.StageResult`).
    input
        The recording, trial folder or ``gaitlab id`` folder read.
    events_from
        The event source asked for (``auto``, ``forceplates``, a marker method ...).
    input_kind_
        What the input was (:class:`gaitlab.phases.Kinetics` ``kind``).
    events_method_
        The event method used, in words.
    event_sources_
        Event source -> number of HS / TO events it gave.
    sides_
        Side -> :func:`gaitlab.phases.summary` (strides accepted / dropped, CP / CD / PP / SW durations, s and %).
    agreement_
        Method -> HS / TO / all -> signed error statistics (ms) against the reference events.
    marker_map_
        The marker map in effect (:func:`gaitlab.markersets.record`), only when there was one.
    """

    kind: ClassVar[str] = "phases"
    input: str
    events_from: str
    input_kind_: str
    events_method_: str
    event_sources_: dict[str, int] = OMIT
    sides_: dict[str, dict[str, Any]]
    agreement_: dict[str, Any]
    marker_map_: dict[str, Any] | None = OMIT


__all__ = ["PhasesResult"]
