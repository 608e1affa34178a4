"""``gaitlab info FILE [--json]`` and ``gaitlab ingest FILE -o DIR``.

Imported only when one of the two commands runs (``gaitlab.cli.COMMANDS``), so ``gaitlab --help``
stays fast with the imports at module level.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from gaitlab.cli.options import out_option
from gaitlab.events import CONTACT_THRESHOLD_N
from gaitlab.io.atomic import to_json
from gaitlab.io.read import info_dict
from gaitlab.results.ingest import IngestResult
from gaitlab.stages.ingest import run as run_ingest

FORMAT_HELP = "Force a reader (c3d, trc, cortex, mvnx, xsens, leg2d, winter, gaitmap_mocap, biomec, gaitkit, trial)."


def _human(d: dict[str, Any]) -> str:
    if "rows" in d and "markers" not in d:
        return f"{d['source']}\n  format   {d['format']}\n  rows     {d['rows']}\n  columns  {', '.join(d['columns'])}"
    lines = [f"{d.get('source')}"]
    dur = d.get("duration_s") or 0.0
    lines.append(f"  format          {d.get('format')}")
    lines.append(f"  frames          {d['frames']} at {d['point_rate']:g} Hz ({dur:.2f} s)")
    mk = d["markers"]
    lines.append(f"  markers ({len(mk)})    {', '.join(mk[:30])}{' ...' if len(mk) > 30 else ''}")
    ar = d.get("analog_rate")
    lines.append(f"  analog channels {d['analog_channels']}" + (f" at {ar:g} Hz" if ar else ""))
    lines.append(f"  force plates    {d['force_plates']}")
    ev = d.get("events", [])
    lines.append(f"  events ({len(ev)})")
    for e in ev:
        lines.append(f"    {e['time']:8.3f} s  {e['side']:<7} {e['label'] or '(no label)'}")
    s = d.get("subject", {})
    mass = f"{s['mass']:g} kg" if s.get("mass") is not None else "unknown"
    height = f"{s['height']:g} m" if s.get("height") is not None else "unknown"
    lines.append(f"  subject         mass {mass}, height {height}")
    mo = d.get("model_outputs", [])
    if mo:
        lines.append(f"  model outputs ({len(mo)}) {', '.join(mo[:12])}{' ...' if len(mo) > 12 else ''}")
    gaps = {k: v for k, v in d.get("gaps", {}).items() if v["count"]}
    if gaps:
        lines.append(f"  gaps ({len(gaps)} markers)")
        for k, v in sorted(gaps.items(), key=lambda kv: -kv[1]["longest"])[:15]:
            lines.append(f"    {k:<12} {v['count']} gaps, longest {v['longest']} frames")
    else:
        lines.append("  gaps            none")
    for n in d.get("notes", []):
        lines.append(f"  note: {n}")
    return "\n".join(lines)


@click.command("info")
@click.argument("file", type=click.Path())
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object instead of text.")
@click.option("--format", "fmt", default=None, help=FORMAT_HELP)
def info(file: str, as_json: bool, fmt: str | None) -> None:
    """Summarise FILE: rates, frames, markers, analogs, force plates, events, subject, gaps."""
    d = info_dict(file, fmt)
    click.echo(to_json(d) if as_json else _human(d), nl=not as_json)


@click.command("ingest")
@click.argument("file", type=click.Path())
@out_option(help="Output trial directory.")
@click.option("--mass", type=float, default=None, help="Subject mass (kg); overrides the file.")
@click.option("--height", type=float, default=None, help="Subject height (m); overrides the file.")
@click.option("--format", "fmt", default=None, help=FORMAT_HELP)
@click.option("--fz-threshold", type=float, default=CONTACT_THRESHOLD_N, show_default=True,
              help="C3D: mask the COP where |Fz| is below this (N).")
@click.option("--figures", is_flag=True, help="Also draw ingest_overview.png (plate forces, marker coverage).")
@click.option("--json", "as_json", is_flag=True, help="Print results.json to stdout.")
@click.pass_context
def ingest(ctx: click.Context, file: str, out: str, mass: float | None, height: float | None, fmt: str | None,
           fz_threshold: float, figures: bool, as_json: bool) -> None:
    """Read FILE into the trial directory OUT (trial.json + tables, results.json; the overview figure with
    --figures)."""
    run_ingest(Path(file), Path(out), mass=mass, height=height, format=fmt, fz_threshold=fz_threshold,
               figures=figures)
    path = Path(out) / "results.json"
    if as_json:
        click.echo(path.read_text(encoding="utf-8"), nl=False)  # the file the stage wrote
        return
    res = IngestResult.read(path)
    quiet = bool(ctx.obj and ctx.obj.get("quiet"))
    if not quiet:
        click.echo(f"{out}: {res.frames_} frames, {len(res.markers_)} markers, {res.force_plates_} force plates, "
                   f"{len(res.events_)} events")
        for w in res.warnings_:
            click.echo(f"  warning: {w}")
