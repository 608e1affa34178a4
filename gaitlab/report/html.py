"""Assemble one self-contained HTML file from stage output folders.

Each stage folder holds ``results.json`` with ``checks`` (published number next to
gaitlab's), ``warnings``, ``figures`` and ``tables`` (see docs/dev/contracts.md).  The
report embeds every figure as base64 PNG and every table inline: no external resource is
referenced, so it opens anywhere with no software installed (MNE-Python's Report is the
model).  Every string that comes from an input file is HTML-escaped.
"""

from __future__ import annotations

import base64
import csv
import html
import json
from pathlib import Path
from typing import Any

from gaitlab import __version__

CSS = """
body{font-family:-apple-system,Segoe UI,Helvetica,Arial,sans-serif;margin:0;color:#1d2733;background:#f6f7f9}
header{background:#1d3557;color:#fff;padding:18px 32px}header h1{margin:0;font-size:24px}
header p{margin:4px 0 0;opacity:.85}nav{padding:8px 32px;background:#e9eef5;font-size:14px}
nav a{margin-right:14px;color:#1d3557;text-decoration:none}main{padding:8px 32px 40px;max-width:1200px}
section{background:#fff;border-radius:8px;padding:16px 22px;margin:18px 0;box-shadow:0 1px 3px rgba(0,0,0,.08)}
h2{margin-top:4px;color:#1d3557}table{border-collapse:collapse;font-size:13px;margin:8px 0}
th,td{border:1px solid #d5dbe3;padding:4px 8px;text-align:left}th{background:#eef2f7}
td.num{text-align:right;font-variant-numeric:tabular-nums}.pass{color:#1a7f37;font-weight:600}
.fail{color:#c62828;font-weight:600}.na{color:#777}figure{margin:12px 0;display:inline-block;max-width:100%}
figure img{max-width:100%;border:1px solid #e3e7ee}figcaption{font-size:13px;color:#444}
.warn{background:#fff4e5;border-left:4px solid #f0a020;padding:6px 10px;margin:6px 0;font-size:13px}
.summary{display:flex;gap:16px;flex-wrap:wrap}.card{background:#eef2f7;border-radius:6px;padding:8px 14px}
.card b{font-size:20px;display:block}details{margin:8px 0}pre{font-size:12px;white-space:pre-wrap}
"""


def esc(x: Any) -> str:
    return html.escape(str(x), quote=True)


def fmt(x: Any) -> str:
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, float):
        return f"{x:.4g}"
    if isinstance(x, list | tuple):
        return "[" + ", ".join(fmt(v) for v in x[:8]) + (", …" if len(x) > 8 else "") + "]"
    if x is None:
        return "—"
    return str(x)


def _checks_table(checks: list[dict[str, Any]]) -> str:
    if not checks:
        return ""
    rows = []
    for c in checks:
        ok = c.get("pass")
        cls, word = ("pass", "pass") if ok is True else ("fail", "FAIL") if ok is False else ("na", "info")
        rows.append(
            "<tr>" + "".join([
                f"<td>{esc(c.get('name', ''))}</td>",
                f"<td class=num>{esc(fmt(c.get('measured')))}</td>",
                f"<td class=num>{esc(fmt(c.get('published')))}</td>",
                f"<td>{esc(c.get('unit', ''))}</td>",
                f"<td>{esc(fmt(c.get('tolerance')))}</td>",
                f"<td class={cls}>{word}</td>",
                f"<td>{esc(c.get('source', ''))}</td>",
            ]) + "</tr>")
    head = "<tr><th>quantity</th><th>gaitlab</th><th>published</th><th>unit</th><th>tolerance</th>" \
           "<th>result</th><th>source</th></tr>"
    return f"<h3>Published values</h3><table>{head}{''.join(rows)}</table>"


def _csv_table(path: Path, max_rows: int = 12) -> str:
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = [r for _, r in zip(range(max_rows + 1), csv.reader(fh), strict=False)]
    except (OSError, UnicodeDecodeError):
        return ""
    if not rows:
        return ""
    head = "".join(f"<th>{esc(h)}</th>" for h in rows[0][:14])
    body = "".join("<tr>" + "".join(f"<td class=num>{esc(v)}</td>" for v in r[:14]) + "</tr>" for r in rows[1:])
    more = " (first rows)" if len(rows) > max_rows else ""
    return f"<table><tr>{head}</tr>{body}</table><p class=na>{esc(path.name)}{more}</p>"


def _scalars(d: dict[str, Any], prefix: str = "", depth: int = 0, out: list | None = None) -> list:
    out = [] if out is None else out
    skip = {"checks", "warnings", "figures", "tables"}
    for k, v in d.items():
        if k in skip or len(out) >= 40:
            continue
        name = f"{prefix}{k}"
        if isinstance(v, dict) and depth < 3:
            _scalars(v, name + ".", depth + 1, out)
        elif isinstance(v, int | float | str | bool) and not isinstance(v, str) or (isinstance(v, str) and len(v) < 60):
            out.append((name, v))
    return out


def stage_section(name: str, folder: Path) -> tuple[str, dict[str, int]]:
    """HTML section for one stage folder, and its pass / fail counts."""
    rj = folder / "results.json"
    res: dict[str, Any] = json.loads(rj.read_text()) if rj.is_file() else {}
    checks = res.get("checks", []) or []
    counts = {"pass": sum(c.get("pass") is True for c in checks), "fail": sum(c.get("pass") is False for c in checks)}
    parts = [f"<section id='{esc(name)}'><h2>{esc(name)}</h2>"]
    for w in res.get("warnings", []) or []:
        parts.append(f"<div class=warn>{esc(w)}</div>")
    parts.append(_checks_table(checks))
    figs = res.get("figures", []) or []
    for f in figs:
        fname = f.get("file") if isinstance(f, dict) else str(f)
        cap = f.get("caption", "") if isinstance(f, dict) else ""
        p = folder / str(fname)
        if p.is_file() and p.resolve().is_relative_to(folder.resolve()):
            b64 = base64.b64encode(p.read_bytes()).decode()
            parts.append(f"<figure><img alt='{esc(cap or fname)}' src='data:image/png;base64,{b64}'>"
                         f"<figcaption>{esc(cap)}</figcaption></figure>")
    for t in res.get("tables", []) or []:
        fname = t.get("file") if isinstance(t, dict) else str(t)
        p = folder / str(fname)
        if p.is_file() and p.resolve().is_relative_to(folder.resolve()):
            parts.append(f"<h3>{esc(t.get('caption', fname) if isinstance(t, dict) else fname)}</h3>")
            parts.append(_csv_table(p))
    sc = _scalars(res)
    if sc:
        rows = "".join(f"<tr><td>{esc(k)}</td><td class=num>{esc(fmt(v))}</td></tr>" for k, v in sc)
        parts.append(f"<details><summary>Key numbers ({len(sc)})</summary><table>{rows}</table></details>")
    parts.append("</section>")
    return "".join(parts), counts


def build_report(stage_dirs: dict[str, str | Path], title: str, provenance: dict[str, Any]) -> str:
    """Return the HTML text of a report over ``stage_dirs`` (name -> output folder)."""
    sections, total = [], {"pass": 0, "fail": 0}
    for name, folder in stage_dirs.items():
        sec, counts = stage_section(name, Path(folder))
        sections.append(sec)
        total["pass"] += counts["pass"]
        total["fail"] += counts["fail"]
    nav = "".join(f"<a href='#{esc(n)}'>{esc(n)}</a>" for n in stage_dirs)
    cards = (f"<div class=summary><div class=card><b>{len(stage_dirs)}</b>stages</div>"
             f"<div class=card><b class=pass>{total['pass']}</b>published values reproduced</div>"
             f"<div class=card><b class=fail>{total['fail']}</b>outside tolerance</div></div>")
    prov = esc(json.dumps(provenance, indent=2, sort_keys=True, default=str))
    return (
        "<!DOCTYPE html><html lang=en><head><meta charset=utf-8>"
        f"<title>{esc(title)}</title><style>{CSS}</style></head><body>"
        f"<header><h1>{esc(title)}</h1><p>gaitlab {esc(__version__)}</p></header><nav>{nav}"
        "<a href='#provenance'>provenance</a></nav><main>"
        f"<section><h2>Summary</h2>{cards}</section>{''.join(sections)}"
        f"<section id=provenance><h2>Provenance</h2><pre>{prov}</pre></section>"
        "</main></body></html>\n"
    )
