"""Run every ``bench/bench_*.py`` and merge the results into ``bench/results.json``.

Usage: ``python -m bench.run [topic ...]`` (default: all).  Each module's ``run()`` returns
``{"name": {"value", "unit", "baseline", "ratio", "note"}}``; results are stored keyed by module
(``bench_ingest`` ...), so running one topic keeps the others' previous entries.  A benchmark that
raises is recorded as ``{"error": "..."}`` and the others still run; the exit code is 1 if any failed.
The file is written atomically (sorted keys, 10 significant digits).
"""

from __future__ import annotations

import importlib
import json
import platform
import sys
import time
import traceback
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results.json"


def discover() -> list[str]:
    """Module names of all benchmarks, sorted."""
    return sorted(p.stem for p in HERE.glob("bench_*.py"))


def run_one(name: str) -> tuple[dict[str, Any], float]:
    """Import ``bench.<name>`` and call its ``run()``; errors become ``{"error": ...}``."""
    t0 = time.perf_counter()
    try:
        mod = importlib.import_module(f"bench.{name}")
        out = mod.run()
        if not isinstance(out, dict):
            raise TypeError(f"run() returned {type(out).__name__}; expected dict")
    except Exception as exc:  # noqa: BLE001 - one failing bench must not stop the others
        tb = traceback.format_exc(limit=3).strip().splitlines()
        out = {"error": f"{type(exc).__name__}: {exc}", "where": tb[-3:] if len(tb) >= 3 else tb}
    return out, time.perf_counter() - t0


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def table(results: dict[str, dict[str, Any]]) -> str:
    """Plain-text table of module / metric / value / unit / baseline / ratio."""
    rows = [("module", "metric", "value", "unit", "baseline", "ratio")]
    for mod, metrics in sorted(results.items()):
        if "error" in metrics:
            rows.append((mod, "ERROR", str(metrics["error"])[:60], "", "", ""))
            continue
        for name, m in sorted(metrics.items()):
            if not isinstance(m, dict):
                continue
            rows.append((mod, name, _fmt(m.get("value")), str(m.get("unit", "")), _fmt(m.get("baseline")),
                         _fmt(m.get("ratio"))))
    widths = [max(len(r[i]) for r in rows) for i in range(6)]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)) for r in rows)


def main(argv: list[str] | None = None) -> int:
    sys.path.insert(0, str(HERE.parent))
    from gaitlab.allocator import tune_allocator
    from gaitlab.io.atomic import write_json

    tune_allocator()  # measure gaitlab as its entry points run it (baselines run in the same process)

    names = list(argv if argv is not None else sys.argv[1:]) or discover()
    unknown = [n for n in names if f"bench_{n}" not in discover() and n not in discover()]
    if unknown:
        print(f"bench: error: unknown benchmark(s) {unknown}; available: {discover()}", file=sys.stderr)
        return 2
    names = [n if n.startswith("bench_") else f"bench_{n}" for n in names]
    try:
        merged = json.loads(RESULTS.read_text(encoding="utf-8")) if RESULTS.is_file() else {}
    except json.JSONDecodeError:
        merged = {}
    merged.pop("_meta", None)
    failed = 0
    fresh: dict[str, dict[str, Any]] = {}
    for name in names:
        out, seconds = run_one(name)
        failed += "error" in out
        fresh[name] = out
        print(f"bench: {name} {'FAILED' if 'error' in out else 'done'} in {seconds:.1f} s", file=sys.stderr)
    merged.update(fresh)
    merged["_meta"] = {"python": platform.python_version(), "machine": platform.machine(),
                       "processor_count": __import__("os").cpu_count()}
    write_json(RESULTS, merged)
    print(table(fresh))
    print(f"bench: results in {RESULTS}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
