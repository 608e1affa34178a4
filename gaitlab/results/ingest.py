"""The ingest stage's ``results.json`` as a typed result (``$defs/ingest`` of ``docs/results.schema.json``)."""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

from gaitlab.results import OMIT, StageResult


@dataclasses.dataclass(kw_only=True)
class IngestResult(StageResult):
    """The ingest stage's results.json: the trial's summary (:meth:`gaitlab.trial.Trial.summary`), the reader's
    notes and the consistency checks; fields ending in ``_`` are what the stage found, ``input`` what it was given.

    Parameters
    ----------
    input
        The recording read.
    source_, format_, sha256_
        The file the reader opened, its format, its sha256 (None when the input is not one file).
    frames_, point_rate_, duration_s_
        Marker frames, marker rate (Hz) and duration (s).
    markers_, model_outputs_
        Marker and model-output (Plug-in Gait angles, moments ...) names.
    analog_rate_, analog_channels_, force_plates_
        Analog rate (Hz, None without analogs), analog channels, number of force plates.
    events_
        The file's events: ``{"label", "side", "time"}`` (time s from the first frame).
    gaps_
        Marker -> ``{"count", "longest"}`` (gaps, longest gap in frames).
    subject_
        ``{"mass", "height"}`` (kg, m; None when unknown) after the command-line overrides.
    lab_rotation_
        3 x 3 rotation from the file's frame to gaitlab's lab frame.
    notes_
        The reader's notes.
    consistency_checks_
        :func:`gaitlab.trial_checks.plate_checks` (no published value applies to reading a file).
    checks_, warnings_, figures_, tables_
        As every stage (:class:`gaitlab.results.StageResult`; ``checks_`` is empty).
    """

    kind: ClassVar[str] = "ingest"
    input: str
    source_: str = OMIT
    sha256_: str | None
    format_: str
    frames_: int
    point_rate_: float
    duration_s_: float
    markers_: list[str]
    analog_rate_: float | None = OMIT
    analog_channels_: int = OMIT
    force_plates_: int
    events_: list[dict[str, Any]]
    gaps_: dict[str, dict[str, int]]
    subject_: dict[str, Any]
    model_outputs_: list[str] = OMIT
    lab_rotation_: list[list[float]] = OMIT
    notes_: list[str] = OMIT
    consistency_checks_: list[dict[str, Any]] = OMIT

    @classmethod
    def from_summary(cls, summary: dict[str, Any], **fields: Any) -> IngestResult:
        """A result from :meth:`gaitlab.trial.Trial.summary` (its keys become the ``_`` fields) plus ``fields``.

        Parameters
        ----------
        summary
            The trial's summary (results.json keys: ``format``, ``frames``, ...).
        fields
            The other fields, by field name (``input``, ``notes_``, ``warnings_`` ...).
        """
        return cls(**{f"{k}_": v for k, v in summary.items()}, **fields)


__all__ = ["IngestResult"]
