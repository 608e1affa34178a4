"""Stage ``phases``: gait events and CP / CD / PP / SW phases (files -> files).

``run(input, outdir, side=None, events_from="auto", imu=None, max_stride=3.0)`` reads

* a ``gaitlab id`` output directory (``joints.csv``: ``time`` s, ``{l,r}_ankle_angle`` rad
  dorsiflexion +, ``{l,r}_ankle_moment`` N·m internal plantarflexion +; ``events.csv`` (any layout
  :func:`gaitlab.io.events.read_events_csv` reads); ``results.json`` with ``mass``), or
* any recording / trial directory :func:`gaitlab.io.read.read_trial` reads: with Plug-in Gait ankle
  angles (and moments) as model outputs they are used; otherwise the ankle angle and moment are
  computed by the id stage (:func:`gaitlab.stages.id.compute`, body mass from the option, the
  file or the plates); reading: :mod:`gaitlab.io.ankle`,

finds HS / TO (default: force-plate events where a foot is on a plate, the file's or marker
events elsewhere, each with its source), FF and MDF on the ankle angle, and writes

* ``events.csv`` — every event found (:mod:`gaitlab.io.events`: ``time, side, label, source,
  stride``), FF / MDF of each accepted stance;
* ``phases.csv`` — one row per HS (:data:`gaitlab.phases.STRIDE_COLUMNS`): stances (CP, CD, PP)
  even without the next HS, SW and % of cycle where it exists, dropped rows with their reason;
* ``events.png`` — events on ankle angle and moment against time;
* ``results.json``.
"""

from __future__ import annotations

from pathlib import Path

from gaitlab import markersets
from gaitlab import phases as ph
from gaitlab.io.ankle import EVENTS_FROM, read_strides
from gaitlab.io.atomic import write_csv
from gaitlab.io.events import write_events_csv
from gaitlab.io.marker_map import load_marker_map
from gaitlab.report.phases_figures import events_figure
from gaitlab.results import OMIT
from gaitlab.results.phases import PhasesResult

__all__ = ["EVENTS_FROM", "PhasesResult", "run"]


def run(input: Path, outdir: Path, side: str | None = None, events_from: str = "auto", imu: Path | None = None,
        mass: float | None = None, max_stride: float = 3.0, marker_map: str | Path | None = None) -> dict:
    """Detect events and phases of ``input``; write events.csv, phases.csv, the figure and results.json.

    ``marker_map``: a marker-map TOML (:func:`gaitlab.io.marker_map.read_marker_map`) for the kinematics of a
    marker set gaitlab does not know; recorded as ``marker_map`` in results.json."""
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    mm = load_marker_map(marker_map)
    kin, sides, ev_tab, table, method, warnings, agreement = read_strides(input, side, events_from, imu, mass,
                                                                          max_stride, mm)
    write_events_csv(outdir / "events.csv", ph.stance_events(ev_tab, table))
    write_csv(outdir / "phases.csv", table)
    events_figure(kin, sides, table, outdir / "events.png")
    sources = {str(k): int(v) for k, v in ev_tab["source"].value_counts().sort_index().items()}
    result = PhasesResult(
        input=str(input), events_from=events_from, input_kind_=kin.kind, events_method_=method,
        event_sources_=sources, sides_=ph.summary(table), agreement_=agreement,
        checks_=ph.agreement_checks(agreement), warnings_=warnings + kin.notes,
        figures_=[{"file": "events.png", "caption": "Ankle angle and moment against time with HS, FF, MDF and "
                   f"TO of the accepted stances (events from {method})."}],
        tables_=[{"file": "events.csv", "caption": "Every event found (s, recording time): HS / TO with their "
                  "source, FF / MDF of each accepted stance; stride = the stance they belong to."},
                 {"file": "phases.csv", "caption": "Per stance / stride: event times, CP/CD/PP (and SW) durations "
                  "(s) and % cycle where the next HS exists; dropped rows with the reason."}],
        # only with a map: outputs without one stay as they were
        marker_map_=OMIT if mm is None else markersets.record(mm, marker_map))
    return result.write_dict(outdir / "results.json")
