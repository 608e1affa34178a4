"""``gaitlab phases`` and ``gaitlab stiffness``: thin click layers over the stage ``run`` functions."""

from __future__ import annotations

from pathlib import Path

import click

from gaitlab.results.phases import PhasesResult
from gaitlab.results.stiffness import StiffnessResult

#: --events-from: gaitlab.stages.phases.EVENTS_FROM (kept here as text so `gaitlab --help` imports nothing)
_EVENTS = click.Choice(["auto", "file", "forceplates", "markers", "imu", "zeni", "oconnor2007", "oconnor", "desailly",
                        "ghoussayni", "bruening", "hreljac"])
_SIDE = click.Choice(["left", "right", "both"])


def _common(f):
    f = click.option("--json", "as_json", is_flag=True, help="Print results.json to stdout.")(f)
    f = click.option("--marker-map", "marker_map", default=None, type=click.Path(dir_okay=False),
                     help="TOML naming which labels play which anatomical role, for a marker set gaitlab does not "
                          "know (see gaitlab.io.marker_map.read_marker_map); recorded in results.json.")(f)
    f = click.option("--max-stride", default=3.0, show_default=True, type=float,
                     help="Longest plausible stride (s); longer strides are dropped as a missed heel strike.")(f)
    f = click.option("--mass", default=None, type=float, help="Body mass (kg); overrides the file's.")(f)
    f = click.option("--imu", default=None, type=click.Path(exists=True, dir_okay=False),
                     help="Synchronous foot-IMU CSV (gaitmap layout) for --events-from imu.")(f)
    f = click.option("--events-from", "events_from", default="auto", show_default=True, type=_EVENTS,
                     help="Event source; auto: force-plate events where a foot is on a plate, the file's (else "
                          "marker) events elsewhere; markers: the default marker method (O'Connor); or a marker "
                          "method by name (docs/methods/events.md).")(f)
    f = click.option("--side", default="both", show_default=True, type=_SIDE, help="Side(s) to analyse.")(f)
    f = click.option("-o", "--out", "out", required=True, type=click.Path(file_okay=False), help="Output folder.")(f)
    f = click.argument("input", type=click.Path(exists=True))(f)
    return f


def _echo(result: type[PhasesResult] | type[StiffnessResult], as_json: bool, out: str) -> None:
    """Print the results.json the stage wrote into ``out`` (``--json``), else where it is and its warnings."""
    path = Path(out) / "results.json"
    if as_json:
        click.echo(path.read_text(encoding="utf-8"), nl=False)  # the file the stage wrote
        return
    click.echo(f"wrote {out}/results.json")
    for w in result.read(path).warnings_:
        click.echo(f"  warning: {w}", err=True)


@click.command("phases")
@_common
def phases(input: str, out: str, side: str, events_from: str, imu: str | None, mass: float | None,
           max_stride: float, as_json: bool, marker_map: str | None) -> None:
    """Gait events (HS, FF, MDF, TO) and CP / CD / PP / SW phases of INPUT.

    INPUT: a recording, a trial directory or a `gaitlab id` output directory.
    """
    from gaitlab.stages.phases import run

    run(Path(input), Path(out), side=None if side == "both" else side, events_from=events_from,
              imu=Path(imu) if imu else None, mass=mass, max_stride=max_stride, marker_map=marker_map)
    _echo(PhasesResult, as_json, out)


@click.command("stiffness")
@_common
@click.option("--phases", "phases_dir", default=None, type=click.Path(exists=True),
              help="Reuse the strides of a `gaitlab phases` output folder (its phases.csv).")
@click.option("--theta0", default=0.0, show_default=True, type=float,
              help="Angle (rad) where the piecewise model switches stiffness.")
def stiffness(input: str, out: str, side: str, events_from: str, imu: str | None, mass: float | None,
              max_stride: float, as_json: bool, marker_map: str | None, phases_dir: str | None,
              theta0: float) -> None:
    """Ankle quasi-stiffness of INPUT: per-phase regressions, mid-stance tangent, design model and figures."""
    from gaitlab.stages.stiffness import run

    run(Path(input), Path(out), side=None if side == "both" else side, events_from=events_from,
              imu=Path(imu) if imu else None, mass=mass, phases=Path(phases_dir) if phases_dir else None,
              theta0=theta0, max_stride=max_stride, marker_map=marker_map)
    _echo(StiffnessResult, as_json, out)
