"""Assemble one self-contained HTML file from stage output folders.

Each stage folder holds ``results.json`` with ``checks`` (published number next to
gaitlab's), ``warnings``, ``figures`` and ``tables`` (see docs/dev/contracts.md), and the
pipeline's cache manifest ``.gaitlab-stage.json`` (input sha256 / upstream keys, options).
The report reads like a review sheet:

1. **summary** — pass count over every published value, and each value outside its
   tolerance listed with its stage, gaitlab's number and the published one;
2. **one section per stage** — figures first at their natural width, then the checks
   table, warnings, and the CSV tables and key numbers folded away;
3. **provenance** — every input with its sha256, each stage's configuration and cache key,
   the gaitlab, Python and dependency versions.

Every figure is embedded as base64 PNG and every table inline: no external resource is
referenced, so it opens anywhere with no software installed (MNE-Python's Report is the
model).  Every string that comes from an input file is HTML-escaped.  The output holds no
timestamp: the same stage folders give the same bytes.
"""

from __future__ import annotations

import base64
import csv
import html
import importlib.metadata
import json
import math
import platform
import re
from pathlib import Path
from typing import Any

from gaitlab import __version__

#: Name of the pipeline's per-stage cache manifest (written by gaitlab.pipeline).
MANIFEST = ".gaitlab-stage.json"

#: Keys every stage's results carry by contract; everything else is the stage's own.
CONTRACT_KEYS = ("checks", "warnings", "figures", "tables")

CSS = """
*{box-sizing:border-box}
body{font-family:-apple-system,"Segoe UI",Helvetica,Arial,sans-serif;margin:0;color:#1d2733;background:#f4f6f9;
font-size:15px;line-height:1.45}
header{background:#1d3557;color:#fff;padding:18px 32px}header h1{margin:0;font-size:24px}
header p{margin:4px 0 0;opacity:.85}
nav{position:sticky;top:0;z-index:2;padding:8px 32px;background:#e4ebf4;font-size:14px;border-bottom:1px solid #cfd8e3}
nav a{margin-right:14px;color:#1d3557;text-decoration:none;white-space:nowrap}nav a:hover{text-decoration:underline}
nav .bad{color:#c62828;font-weight:600}
main{padding:8px 32px 40px;max-width:1240px;margin:0 auto}
section{background:#fff;border-radius:8px;padding:16px 24px;margin:18px 0;box-shadow:0 1px 3px rgba(0,0,0,.08)}
h2{margin:4px 0 8px;color:#1d3557}h2 small{font-weight:400;color:#667;font-size:14px;margin-left:8px}
h3{margin:16px 0 6px;font-size:16px;color:#24476b}
table{border-collapse:collapse;font-size:13px;margin:6px 0}
th,td{border:1px solid #dde3ea;padding:3px 8px;text-align:left;vertical-align:top}th{background:#eef2f7}
td.num{text-align:right;font-variant-numeric:tabular-nums;white-space:nowrap}
td.src{color:#556;font-size:12px;max-width:420px}
tr.failrow td{background:#fff5f5}
.pass{color:#1a7f37;font-weight:600}.fail{color:#c62828;font-weight:600}.na{color:#777}
.mono{font-family:ui-monospace,Menlo,Consolas,monospace;font-size:12px;word-break:break-all}
td.sha{font-size:11px;white-space:nowrap;word-break:normal}
figure{margin:14px 0 18px;max-width:100%}
figure img{display:block;max-width:100%;height:auto;border:1px solid #e3e7ee}
figcaption{font-size:13px;color:#444;margin-top:4px;max-width:900px}
.warn{background:#fff4e5;border-left:4px solid #f0a020;padding:4px 10px;margin:4px 0;font-size:13px}
.summary{display:flex;gap:14px;flex-wrap:wrap;margin:4px 0 10px}
.card{background:#eef2f7;border-radius:6px;padding:8px 16px;min-width:150px}
.card b{font-size:24px;display:block}
.ok{background:#e8f5ec;border-left:4px solid #1a7f37;padding:6px 10px;font-size:14px}
details{margin:8px 0}summary{cursor:pointer;color:#24476b;font-weight:600;font-size:14px}
pre{font-size:12px;white-space:pre-wrap;background:#f6f8fa;padding:8px;border-radius:4px}
p.meta{margin:0 0 8px;color:#556;font-size:13px}
"""


def esc(x: Any) -> str:
    """HTML-escape ``str(x)`` (quotes too: safe inside attributes)."""
    return html.escape(str(x), quote=True)


def fmt(x: Any) -> str:
    """Short human-readable form of a JSON value (4 significant digits, lists cut at 8 items)."""
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, float):
        return "—" if not math.isfinite(x) else f"{x:.4g}"
    if isinstance(x, list | tuple):
        return "[" + ", ".join(fmt(v) for v in x[:8]) + (", …" if len(x) > 8 else "") + "]"
    if x is None:
        return "—"
    return str(x)


def fmt_pair(measured: Any, published: Any) -> tuple[str, str]:
    """Both numbers with 4 significant digits, or more (up to 10) until they differ.

    A failed ``20.0002 <= 20`` check must not read "20 vs 20".
    """
    if not all(isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
               for v in (measured, published)) or measured == published:
        return fmt(measured), fmt(published)
    for digits in range(4, 11):
        a, b = f"{measured:.{digits}g}", f"{published:.{digits}g}"
        if a != b:
            return a, b
    return a, b


def _anchor(name: str) -> str:
    """A safe fragment id for a stage name (the visible name is escaped separately)."""
    return "stage-" + re.sub(r"[^A-Za-z0-9_-]", "_", str(name))


def _read_json(path: Path) -> dict[str, Any]:
    try:
        d = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return {}
    return d if isinstance(d, dict) else {}


def _inside(folder: Path, name: Any) -> Path | None:
    """``folder / name`` when it is a file inside ``folder`` (no path escape), else None."""
    p = folder / str(name)
    try:
        if p.is_file() and p.resolve().is_relative_to(folder.resolve()):
            return p
    except (OSError, ValueError):
        return None
    return None


def _png_width(data: bytes) -> int | None:
    """Pixel width from a PNG's IHDR chunk (None when the bytes are not a PNG)."""
    if len(data) >= 24 and data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR":
        return int.from_bytes(data[16:20], "big")
    return None


def _result_cell(ok: Any) -> str:
    if ok is True:
        return "<td class=pass>pass</td>"
    if ok is False:
        return "<td class=fail>FAIL</td>"
    return "<td class=na>info</td>"


def _checks_table(checks: list[dict[str, Any]], stage: str | None = None) -> str:
    """Published values next to gaitlab's; with ``stage`` a first column links to the stage section."""
    if not checks:
        return ""
    rows = []
    for c in checks:
        c = c if isinstance(c, dict) else {"name": c}
        ok = c.get("pass")
        first = ""
        if stage is not None:
            first = f"<td><a href='#{_anchor(c.get('_stage', stage))}'>{esc(c.get('_stage', stage))}</a></td>"
        meas, pub = fmt_pair(c.get("measured"), c.get("published"))
        rows.append(
            f"<tr{' class=failrow' if ok is False else ''}>" + first + "".join([
                f"<td>{esc(c.get('name', ''))}</td>",
                f"<td class=num>{esc(meas)}</td>",
                f"<td class=num>{esc(pub)}</td>",
                f"<td>{esc(c.get('unit', ''))}</td>",
                f"<td>{esc(fmt(c.get('tolerance')))}</td>",
                _result_cell(ok),
                f"<td class=src>{esc(c.get('source', ''))}</td>",
            ]) + "</tr>")
    head = ("<tr>" + ("<th>stage</th>" if stage is not None else "") + "<th>quantity</th><th>gaitlab</th>"
            "<th>published</th><th>unit</th><th>tolerance</th><th>result</th><th>source</th></tr>")
    return f"<table>{head}{''.join(rows)}</table>"


def _csv_table(path: Path, max_rows: int = 12, max_cols: int = 14) -> str:
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = [r for _, r in zip(range(max_rows + 1), csv.reader(fh), strict=False)]
    except (OSError, UnicodeDecodeError, csv.Error):
        return ""
    if not rows:
        return ""
    head = "".join(f"<th>{esc(h)}</th>" for h in rows[0][:max_cols])
    body = "".join("<tr>" + "".join(f"<td class=num>{esc(v)}</td>" for v in r[:max_cols]) + "</tr>"
                   for r in rows[1:])
    more = []
    if len(rows) > max_rows:
        more.append(f"first {max_rows - 1} rows")
    if len(rows[0]) > max_cols:
        more.append(f"first {max_cols} of {len(rows[0])} columns")
    note = f"{esc(path.name)}" + (f" ({esc(', '.join(more))})" if more else "")
    return f"<table><tr>{head}</tr>{body}</table><p class=meta>{note}</p>"


def _scalars(d: dict[str, Any], prefix: str = "", depth: int = 0, out: list | None = None,
             limit: int = 60) -> list[tuple[str, Any]]:
    """Flatten the stage's own numbers (not the contract keys) into (dotted name, value) pairs."""
    out = [] if out is None else out
    for k, v in d.items():
        if len(out) >= limit:
            break
        if depth == 0 and k in CONTRACT_KEYS:
            continue
        name = f"{prefix}{k}"
        if isinstance(v, dict):
            if depth < 3:
                _scalars(v, name + ".", depth + 1, out, limit)
        elif isinstance(v, bool | int | float) or v is None:
            out.append((name, v))
        elif isinstance(v, str) and len(v) <= 80:
            out.append((name, v))
        elif isinstance(v, list) and v and len(v) <= 12 and all(isinstance(x, int | float) for x in v):
            out.append((name, v))
    return out


def _load_stage(folder: Path) -> tuple[dict[str, Any], dict[str, Any]]:
    """(results.json, manifest) of one stage folder; empty dicts when missing or unreadable."""
    return _read_json(folder / "results.json"), _read_json(folder / MANIFEST)


def _figures_html(folder: Path, figs: list[Any]) -> str:
    parts = []
    for f in figs:
        fname = f.get("file") if isinstance(f, dict) else f
        cap = f.get("caption", "") if isinstance(f, dict) else ""
        p = _inside(folder, fname)
        if p is None:
            continue
        data = p.read_bytes()
        w = _png_width(data)
        width = f" width={w}" if w else ""
        b64 = base64.b64encode(data).decode()
        parts.append(f"<figure><img alt='{esc(cap or fname)}'{width} src='data:image/png;base64,{b64}'>"
                     f"<figcaption>{esc(cap)}</figcaption></figure>")
    return "".join(parts)


def _tables_html(folder: Path, tables: list[Any]) -> str:
    parts = []
    for t in tables:
        fname = t.get("file") if isinstance(t, dict) else t
        cap = t.get("caption", fname) if isinstance(t, dict) else fname
        p = _inside(folder, fname)
        if p is None:
            continue
        parts.append(f"<details><summary>Table: {esc(cap)}</summary>{_csv_table(p)}</details>")
    return "".join(parts)


def stage_section(name: str, folder: Path) -> tuple[str, dict[str, int]]:
    """HTML section for one stage folder, and its pass / fail / info counts."""
    folder = Path(folder)
    res, man = _load_stage(folder)
    checks = [c for c in (res.get("checks") or []) if isinstance(c, dict)]
    counts = {"pass": sum(c.get("pass") is True for c in checks), "fail": sum(c.get("pass") is False for c in checks),
              "info": sum(c.get("pass") not in (True, False) for c in checks)}
    kind = res.get("stage") or man.get("stage") or ""
    sub = f"<small>{esc(kind)}</small>" if kind and kind != name else ""
    parts = [f"<section id='{_anchor(name)}'><h2>{esc(name)}{sub}</h2>"]
    meta = []
    if res.get("input"):
        meta.append(f"input: <span class=mono>{esc(res['input'])}</span>")
    if checks:
        meta.append(f"published values: {counts['pass']} of {counts['pass'] + counts['fail']} within tolerance"
                    + (f", {counts['info']} for information" if counts["info"] else ""))
    if meta:
        parts.append("<p class=meta>" + " · ".join(meta) + "</p>")
    if not res:
        parts.append("<div class=warn>no results.json in this stage folder</div>")
    parts.append(_figures_html(folder, res.get("figures") or []))
    if checks:
        parts.append("<h3>Published values</h3>" + _checks_table(checks))
    warns = res.get("warnings") or []
    if warns:
        parts.append(f"<h3>Warnings ({len(warns)})</h3>" + "".join(f"<div class=warn>{esc(w)}</div>" for w in warns))
    parts.append(_tables_html(folder, res.get("tables") or []))
    sc = _scalars(res)
    if sc:
        rows = "".join(f"<tr><td>{esc(k)}</td><td class=num>{esc(fmt(v))}</td></tr>" for k, v in sc)
        parts.append(f"<details><summary>Key numbers ({len(sc)}; all in results.json)</summary>"
                     f"<table>{rows}</table></details>")
    parts.append("</section>")
    return "".join(parts), counts


def software_versions() -> dict[str, str]:
    """Installed versions of Python and of gaitlab's declared dependencies (importlib.metadata)."""
    out = {"python": platform.python_version()}
    try:
        reqs = importlib.metadata.requires("gaitlab") or []
    except importlib.metadata.PackageNotFoundError:
        reqs = []
    for r in reqs:
        m = re.match(r"\s*([A-Za-z0-9_.-]+)", r)
        if not m:
            continue
        dist = m.group(1)
        try:
            out[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            continue  # an optional extra that is not installed
    return out


def _input_paths(provenance: dict[str, Any]) -> dict[str, str]:
    """Input name -> the path the run resolved (``gaitlab run`` passes them to the report stage)."""
    inputs = provenance.get("inputs")
    if not isinstance(inputs, dict):
        return {}
    return {str(k): str(v.get("path", "")) if isinstance(v, dict) else str(v) for k, v in inputs.items()}


def provenance_section(stage_dirs: dict[str, str | Path], provenance: dict[str, Any]) -> str:
    """Inputs with sha256, stage configuration and cache keys, software versions, raw provenance."""
    names = set(stage_dirs)
    paths = _input_paths(provenance)
    inputs: dict[str, dict[str, Any]] = {}
    stage_rows = []
    for name, folder in stage_dirs.items():
        res, man = _load_stage(Path(folder))
        src = man.get("source") if isinstance(man.get("source"), dict) else {}
        deps = src.get("deps") if isinstance(src.get("deps"), dict) else {}
        upstream = [d for d in deps if d in names]
        for dep, digest in deps.items():
            if dep in names:
                continue
            # the manifest's digest was computed from this run's resolved path (a changed input reruns the stage)
            inputs.setdefault(dep, {"sha256": digest, "path": paths.get(dep, "—"), "used_by": []})
            inputs[dep]["used_by"].append(name)
        opts = src.get("options") if isinstance(src.get("options"), dict) else {}
        key = str(man.get("key", ""))
        stage_rows.append(
            f"<tr><td><a href='#{_anchor(name)}'>{esc(name)}</a></td><td>{esc(src.get('kind', res.get('stage', '')))}"
            f"</td><td>{esc(', '.join(upstream + [d for d in deps if d not in names]))}</td>"
            f"<td class=mono>{esc(json.dumps(opts, sort_keys=True)) if opts else '—'}</td>"
            f"<td class=mono title='{esc(key)}'>{esc(key[:16])}{'…' if len(key) > 16 else ''}</td>"
            f"<td>{esc(src.get('gaitlab', ''))}</td></tr>")
    in_rows = "".join(
        f"<tr><td>{esc(k)}</td><td class=mono>{esc(v['path'])}</td><td class='mono sha'>{esc(v['sha256'])}</td>"
        f"<td>{esc(', '.join(v['used_by']))}</td></tr>" for k, v in sorted(inputs.items()))
    parts = ["<section id=provenance><h2>Provenance</h2>"]
    if in_rows:
        parts.append("<h3>Inputs</h3><table><tr><th>input</th><th>path</th><th>sha256</th><th>used by</th></tr>"
                     f"{in_rows}</table>")
    if stage_rows:
        parts.append("<h3>Stages</h3><table><tr><th>stage</th><th>kind</th><th>depends on</th><th>options</th>"
                     f"<th>cache key</th><th>gaitlab</th></tr>{''.join(stage_rows)}</table>")
    sw = {"gaitlab": __version__, **software_versions()}
    parts.append("<h3>Software</h3><table><tr>" + "".join(f"<th>{esc(k)}</th>" for k in sw) + "</tr><tr>"
                 + "".join(f"<td>{esc(v)}</td>" for v in sw.values()) + "</tr></table>")
    raw = esc(json.dumps(provenance, indent=2, sort_keys=True, default=str))
    parts.append(f"<details><summary>Raw provenance</summary><pre>{raw}</pre></details></section>")
    return "".join(parts)


def summary_section(stage_dirs: dict[str, str | Path], counts: dict[str, dict[str, int]],
                    fails: list[dict[str, Any]], n_warn: dict[str, int]) -> str:
    """Pass count over every published value, the values outside tolerance, and a per-stage overview."""
    n_pass = sum(c["pass"] for c in counts.values())
    n_fail = sum(c["fail"] for c in counts.values())
    n_info = sum(c["info"] for c in counts.values())
    cards = (f"<div class=summary><div class=card><b>{len(stage_dirs)}</b>stages</div>"
             f"<div class=card><b{' class=pass' if not n_fail else ''}>{n_pass} / {n_pass + n_fail}</b>"
             "published values within tolerance</div>"
             f"<div class=card><b class=fail>{n_fail}</b>outside tolerance</div>"
             f"<div class=card><b>{sum(n_warn.values())}</b>warnings</div>"
             + (f"<div class=card><b class=na>{n_info}</b>for information</div>" if n_info else "") + "</div>")
    if fails:
        body = f"<h3>Outside tolerance ({len(fails)})</h3>" + _checks_table(fails, stage="")
    elif n_pass:
        body = f"<p class=ok>Every published value ({n_pass}) is reproduced within its tolerance.</p>"
    else:
        body = "<p class=meta>No stage compared a number with a published value.</p>"
    rows = []
    for name in stage_dirs:
        c = counts[name]
        tot = c["pass"] + c["fail"]
        cls = "fail" if c["fail"] else "pass" if tot else "na"
        rows.append(f"<tr><td><a href='#{_anchor(name)}'>{esc(name)}</a></td>"
                    f"<td class='num {cls}'>{c['pass']} / {tot}</td><td class=num>{n_warn[name]}</td></tr>")
    overview = ("<h3>Stages</h3><table><tr><th>stage</th><th>within tolerance</th><th>warnings</th></tr>"
                f"{''.join(rows)}</table>")
    return f"<section id=summary><h2>Summary</h2>{cards}{body}{overview}</section>"


def build_report(stage_dirs: dict[str, str | Path], title: str, provenance: dict[str, Any]) -> str:
    """Return the HTML text of a report over ``stage_dirs`` (name -> output folder, in pipeline order).

    Parameters
    ----------
    stage_dirs
        Stage name -> its output folder (``results.json``, figures, tables, ``.gaitlab-stage.json``).
    title
        Page title (escaped).
    provenance
        Extra provenance to show verbatim (pipeline name and file, per-stage deps / options);
        input sha256 and stage options are read from the stage manifests as well.
    """
    sections, counts, fails, n_warn = [], {}, [], {}
    for name, folder in stage_dirs.items():
        sec, c = stage_section(name, Path(folder))
        sections.append(sec)
        counts[name] = c
        res = _read_json(Path(folder) / "results.json")
        n_warn[name] = len(res.get("warnings") or [])
        fails += [dict(ch, _stage=name) for ch in (res.get("checks") or [])
                  if isinstance(ch, dict) and ch.get("pass") is False]
    nav = "".join(f"<a href='#{_anchor(n)}'{' class=bad' if counts[n]['fail'] else ''}>{esc(n)}</a>"
                  for n in stage_dirs)
    return (
        "<!DOCTYPE html><html lang=en><head><meta charset=utf-8>"
        "<meta name=viewport content='width=device-width, initial-scale=1'>"
        f"<title>{esc(title)}</title><style>{CSS}</style></head><body>"
        f"<header><h1>{esc(title)}</h1><p>gaitlab {esc(__version__)} · {len(stage_dirs)} stages</p></header>"
        f"<nav><a href='#summary'>summary</a>{nav}<a href='#provenance'>provenance</a></nav><main>"
        f"{summary_section(stage_dirs, counts, fails, n_warn)}{''.join(sections)}"
        f"{provenance_section(stage_dirs, provenance)}"
        "</main></body></html>\n"
    )
