"""``gaitlab stability lyapunov|mos|compare`` — thin layer over :mod:`gaitlab.stages.stability`.

Shared vocabulary (:mod:`gaitlab.cli.options`): ``-o, --out DIR`` (``--outdir`` accepted for one release with
a deprecation note), ``--side left|right`` (``mos``: ``|both``; ``l`` / ``r`` accepted with a note).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from gaitlab.cli.options import out_option, side_option

METHOD_CHOICES = ("gaitlab", "bruijn", "nonan", "nolds")
EVENTS_FROM_CHOICES = ("auto", "file", "c3d", "detect")


def _num(value: float | None, spec: str = ".4f") -> str:
    """A number of results.json for the text output; ``n/a`` for null (e.g. the SD of a single step)."""
    return "n/a" if value is None else format(value, spec)


def _print(outdir: Path, key: str, as_json: bool) -> None:
    """Print the ``key`` section of the results.json the stage wrote into ``outdir`` (read as a StabilityResult)."""
    from gaitlab.io.atomic import to_json
    from gaitlab.results.stability import StabilityResult

    result = StabilityResult.read(outdir / "results.json")
    res = result.results()
    section = res.get(key, {})
    if as_json:
        click.echo(to_json(section), nl=False)
        return
    for w in result.warnings_:
        click.echo(f"gaitlab: warning: {w}", err=True)
    for name, v in section.items():
        if key == "lyapunov":
            click.echo(f"{name}: delay {v['delay']}, dim {v['dim']}, lambda_S {_num(v['lambda_s'])} ± "
                       f"{_num(v['lambda_s_sd'])}, lambda_L {_num(v['lambda_l'])} ± {_num(v['lambda_l_sd'])} "
                       f"(<ln d>/stride, {v['n_windows']} windows of {v['n_strides']} strides, method {v['method']})")
        else:
            ml, ap = v["ml"], v["ap"]
            click.echo(f"{name}: MoS_ML {_num(ml['mean'])} ± {_num(ml['sd'])} m, MoS_AP {_num(ap['mean'])} ± "
                       f"{_num(ap['sd'])} m ({ml['n']} steps), l = {_num(v['l_m'], '.3f')} m")
    for row in res.get("sensitivity", []) if key == "lyapunov" else []:
        ds, dl = row["lambda_s_change_pct"], row["lambda_l_change_pct"]
        click.echo(f"  sensitivity {row['signal']} {row['choice']} = {row['value']}: lambda_S {row['lambda_s']:.4f}"
                   f"{'' if ds is None else f' ({ds:+.1f} %)'}, lambda_L {row['lambda_l']:.4f}"
                   f"{'' if dl is None else f' ({dl:+.1f} %)'}")


@click.group(name="stability")
def stability() -> None:
    """Lyapunov exponents and margins of stability (stability paper §II.E)."""


@stability.command(name="lyapunov")
@click.argument("input", type=click.Path(path_type=Path))
@out_option(help="Output directory.")
@click.option("--method", type=click.Choice(METHOD_CHOICES), default="gaitlab", show_default=True,
              help="Conventions: gaitlab (paper), bruijn (LocalDynamicStability lds_calc.m), nonan (NONANLibrary "
                   "LyE_R.m), nolds (nolds.lyap_r); see docs/methods/stability.md.")
@click.option("--signal", "signals", multiple=True,
              help="com-ml | com-ap | com-vt | MARKER.x|y|z | analog channel | COLUMN (repeatable; default: the three "
                   "CoM velocities).")
@click.option("--strides", type=int, default=None, help="Strides per window [paper: 150].")
@click.option("--windows", type=int, default=None, help="Overlapping windows [paper: 25].")
@click.option("--follow", type=float, default=None, help="Strides to follow neighbour pairs [paper: 10].")
@click.option("--fit-short", default=None, help="lambda_S fit region, strides START:END [paper 0:1; bruijn 0:0.5].")
@click.option("--fit-long", default=None, help="lambda_L fit region, strides START:END [4:10].")
@click.option("--delay", type=int, default=None, help="Embedding delay in samples (default: AMI first minimum).")
@click.option("--dim", type=int, default=None, help="Embedding dimension (default: false nearest neighbours).")
@click.option("--stride-samples", type=int, default=None,
              help="Series already normalised to N samples per stride (no heel strikes needed).")
@click.option("--samples-per-stride", type=int, default=None,
              help="Samples per stride of the time normalisation [paper: 100].")
@click.option("--events", type=click.Path(path_type=Path), default=None, help="Heel strikes: CSV time, side, label.")
@click.option("--events-from", type=click.Choice(EVENTS_FROM_CHOICES), default="auto", show_default=True,
              help="Heel strikes from the events CSV (file), the recording's events (c3d), or detected from "
                   "markers (detect); auto = the first available.")
@side_option(help="Foot whose heel strikes define strides (default: the one with more).")
@click.option("--min-tsep", type=int, default=None,
              help="Temporal neighbour exclusion, samples (default: the method's own).")
@click.option("--sensitivity", is_flag=True,
              help="Also rerun over the choices that move lambda most; table + plot.")
@click.option("--no-figures", is_flag=True, help="Skip the PNG figures.")
@click.option("--json", "as_json", is_flag=True, help="Print the per-signal results as JSON.")
def lyapunov(input: Path, out: str, method: str, signals: tuple[str, ...],
             strides: int | None, windows: int | None, follow: float | None, fit_short: str | None,
             fit_long: str | None, delay: int | None, dim: int | None, stride_samples: int | None,
             samples_per_stride: int | None, events: Path | None, events_from: str, side: str | None,
             min_tsep: int | None, sensitivity: bool, no_figures: bool, as_json: bool) -> None:
    """Short- and long-term maximum Lyapunov exponents (Rosenstein) of INPUT."""
    from gaitlab.stages.stability import run

    outdir = Path(out)
    given: dict[str, Any] = {
        "strides": strides, "windows": windows, "follow": follow, "fit_short": fit_short, "fit_long": fit_long,
        "samples_per_stride": samples_per_stride, "delay": delay, "dim": dim, "stride_samples": stride_samples,
        "side": side, "min_tsep": min_tsep}
    run(input, outdir, analysis="lyapunov", events=events, figures=not no_figures, method=method,
        signals=list(signals) or None, events_from=events_from, sensitivity=sensitivity,
        **{k: v for k, v in given.items() if v is not None})
    _print(outdir, "lyapunov", as_json)


@stability.command(name="mos")
@click.argument("input", type=click.Path(path_type=Path))
@out_option(help="Output directory.")
@click.option("--events", type=click.Path(path_type=Path), default=None, help="Heel strikes: CSV time, side, label.")
@click.option("--events-from", type=click.Choice(EVENTS_FROM_CHOICES), default="auto", show_default=True,
              help="Heel strikes from the events CSV, the recording's events, or detected from markers.")
@side_option(both=True, default="both", help="Side(s) to analyse.")
@click.option("--cutoff", type=float, default=None, help="Low-pass cutoff, Hz [paper: 5].")
@click.option("--no-figures", is_flag=True, help="Skip the PNG figure.")
@click.option("--json", "as_json", is_flag=True, help="Print the per-side results as JSON.")
def mos(input: Path, out: str, events: Path | None, events_from: str, side: str, cutoff: float | None,
        no_figures: bool, as_json: bool) -> None:
    """Margins of stability (Hof 2005) per step and side of INPUT, in m."""
    from gaitlab.stages.stability import run

    outdir = Path(out)
    extra: dict[str, Any] = {} if cutoff is None else {"cutoff": cutoff}
    run(input, outdir, analysis="mos", events=events, side=None if side == "both" else side,
        events_from=events_from, figures=not no_figures, **extra)
    _print(outdir, "mos", as_json)


@stability.command(name="compare")
@click.argument("a", type=click.Path(path_type=Path))
@click.argument("b", type=click.Path(path_type=Path))
@out_option(help="Output directory.")
@click.option("--alpha", type=float, default=None, help="Significance level [paper: 0.01].")
@click.option("--json", "as_json", is_flag=True, help="Print the tests as JSON.")
def compare(a: Path, b: Path, out: str, alpha: float | None, as_json: bool) -> None:
    """Wilcoxon rank-sum (with rank-biserial r) between two 'stability' output directories A and B."""
    from gaitlab.io.atomic import to_json
    from gaitlab.stages.stability import compare as run_compare

    res = run_compare(a, b, Path(out), alpha=alpha)
    if as_json:
        click.echo(to_json(res["tests"]), nl=False)
        return
    for w in res["warnings"]:
        click.echo(f"gaitlab: warning: {w}", err=True)
    for name, r in res["tests"].items():
        star = " *" if r["significant"] else ""
        click.echo(f"{name}: median {r['median_a']:.4g} vs {r['median_b']:.4g}, p = {r['p']:.3g}, "
                   f"r_rb = {r['r_rb']:+.2f} (n {r['n_a']}/{r['n_b']}){star}")
