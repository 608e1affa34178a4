"""``gaitlab prosthesis avspa|sea|admittance [INPUT] -o DIR [--side left|right] [--mode ...] [--json]``."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import click

from gaitlab.cli.options import out_option, side_option
from gaitlab.results.prosthesis import ProsthesisResult
from gaitlab.stages.prosthesis import run as run_stage


def _run(model: str, input: str | None, out: str, mode: str | None, side: str, as_json: bool,
         **options: Any) -> None:
    run_stage(input, out, model=model, mode=mode, side=side, **options)
    path = Path(out) / "results.json"
    if as_json:
        click.echo(path.read_text(encoding="utf-8"), nl=False)  # the file the stage wrote
        return
    res = ProsthesisResult.read(path)
    fails = [c["name"] for c in res.checks_ if not c["pass"]]
    click.echo(f"{model}: {len(res.checks_)} checks, {len(fails)} outside tolerance; "
               f"results in {out}/results.json")
    for w in res.warnings_:
        click.echo(f"warning: {w}", err=True)


def _common(f: Callable[..., Any]) -> Callable[..., Any]:
    f = click.option("--json", "as_json", is_flag=True, help="Print results.json to stdout.")(f)
    f = side_option(default="right", help="Side to read from a 'gaitlab id' directory.")(f)
    f = out_option(help="Output directory.")(f)
    f = click.argument("input", required=False, type=click.Path(exists=True))(f)
    return f


@click.group(name="prosthesis")
def prosthesis() -> None:
    """Prosthesis models over a gait (default gait: the leg2d reference cycle)."""


@prosthesis.command()
@_common
@click.option("--mode", type=click.Choice(["passive", "semi-active", "active"]), default=None,
              help="AVSPA operating mode (default: all three).")
@click.option("--echo-input", type=click.Path(exists=True, file_okay=False), default=None,
              help="Xsens MT Manager exports (both shanks and feet) for the echo-control scenario "
                   "(default: the xsens_opensense dataset).")
@click.option("--sensor-map", type=click.Path(exists=True, dir_okay=False), default=None,
              help="Sensor map for --echo-input (lines 'tibia_r = 00B4227D').")
@click.option("--echo-model", type=click.Path(), default=None,
              help="Echo model from 'gaitlab echo train' (left -> right); default: trained on 70 % of the input.")
def avspa(input: str | None, out: str, side: str, as_json: bool, mode: str | None, echo_input: str | None,
          sensor_map: str | None, echo_model: str | None) -> None:
    """AVSPA variable-stiffness ankle: geometry identification, per-kg gait modes, echo-control scenario."""
    _run("avspa", input, out, mode, side, as_json, echo_input=echo_input, sensor_map=sensor_map,
         echo_model=echo_model)


@prosthesis.command()
@_common
def sea(input: str | None, out: str, side: str, as_json: bool) -> None:
    """SEA transtibial design: drivetrain, plant, controllers, state machine."""
    _run("sea", input, out, None, side, as_json)


@prosthesis.command()
@_common
def admittance(input: str | None, out: str, side: str, as_json: bool) -> None:
    """Admittance control of ankle quasi-stiffness on compliant ground."""
    _run("admittance", input, out, None, side, as_json)
