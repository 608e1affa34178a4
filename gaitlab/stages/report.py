"""Report stage: one self-contained HTML file over the stages of a pipeline run."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from gaitlab.io.atomic import atomic_write_text
from gaitlab.report import build_report
from gaitlab.results.report import ReportResult


def run(input: Path | None, outdir: Path, *, stage_dirs: dict[str, str] | None = None,
        pipeline_name: str = "gaitlab", pipeline_file: str | None = None, title: str | None = None,
        inputs: dict[str, str] | None = None) -> dict:
    """Write ``outdir/report.html`` and ``outdir/results.json`` (:class:`gaitlab.results.report.ReportResult`).

    Parameters
    ----------
    input
        Unused (the report reads every earlier stage); kept for the stage signature.
    stage_dirs
        Stage name -> output folder, in pipeline order.
    inputs
        Pipeline input name -> the path the run resolved (for the provenance section).
    """
    outdir = Path(outdir)
    stage_dirs = dict(stage_dirs or {})
    prov: dict[str, Any] = {"pipeline": pipeline_name, "pipeline_file": pipeline_file, "stages": {}}
    if inputs:
        prov["inputs"] = {k: {"path": str(v)} for k, v in inputs.items()}
    for name, folder in stage_dirs.items():
        man = Path(folder) / ".gaitlab-stage.json"
        if man.is_file():
            m = json.loads(man.read_text())
            prov["stages"][name] = {"key": m.get("key"), "stage": m.get("stage"), "deps": m["source"].get("deps"),
                                    "options": m["source"].get("options")}
    html_text = build_report(stage_dirs, f"gaitlab report — {pipeline_name}", prov)
    atomic_write_text(outdir / "report.html", html_text)
    res = ReportResult(stages=list(stage_dirs), report_="report.html")
    return res.write_dict(outdir / "results.json")
