"""``gaitlab corpus [FILE ...] -o DIR``: every stage on the real-trial corpus (:mod:`gaitlab.corpus`)."""

from __future__ import annotations

import click


@click.command("corpus")
@click.argument("files", nargs=-1, type=click.Path())
@click.option("-o", "--out", "out", default="out/corpus", show_default=True, type=click.Path(file_okay=False),
              help="Output directory (table.csv, index.html, results.json, trials/).")
@click.option("--quick", is_flag=True, help="Only the quick subset (one trial per lab / system).")
@click.option("--stages", default=None,
              help="Comma-separated stages (default info,id,phases,stiffness,ingest-id).")
@click.option("--time-limit", type=float, default=None, help="Time limit per trial (s); default 120.")
@click.option("--mass", type=float, default=None, help="Body mass (kg) for every trial; default: each file's.")
@click.option("--marker-map", "marker_map", default=None, type=click.Path(dir_okay=False),
              help="Marker-map TOML for id, phases and stiffness (see gaitlab.io.marker_map.read_marker_map).")
@click.pass_context
def corpus(ctx: click.Context, files: tuple[str, ...], out: str, quick: bool, stages: str | None,
           time_limit: float | None, mass: float | None, marker_map: str | None) -> None:
    """Run info, id, phases and stiffness on FILES (default: every corpus trial in GAITLAB_DATA).

    Each trial gives results or a one-line error naming the reason; writes DIR/table.csv and DIR/index.html
    (one row per trial) and DIR/results.json (rows and totals).
    """
    from gaitlab import corpus as c

    paths = list(files) or c.trial_files(list(c.QUICK) if quick else None)
    names = tuple(s.strip() for s in stages.split(",")) if stages else c.STAGES + (c.INGEST_ID,)
    quiet = bool(ctx.obj and ctx.obj.get("quiet"))
    res = c.run(paths, out, stages=names, time_limit_s=time_limit or c.TIME_LIMIT_S, mass=mass,
                progress=None if quiet else click.echo, marker_map=marker_map)
    tot = res["totals"]
    click.echo(f"wrote {out}/table.csv, index.html, results.json: {tot['trials']} trials, {tot['seconds']} s")
    for s in names:
        v = tot.get(s)
        if v:
            why = ", ".join(f"{k} {n}" for k, n in v["errors_by_reason"].items())
            click.echo(f"  {s:<10} ran on {v['ran']:>3} of {v['of']}" + (f"  (errors: {why})" if why else ""))
