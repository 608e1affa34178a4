"""gaitlab.stages.ingest: the overview figure off the critical path (issue 16 §3).

``run(...)`` (default ``figures=False``) writes no PNG and lists none; :func:`render_figures` on that directory
then gives the same PNG and the same results.json, byte for byte, as ``run(..., figures=True)``.
"""

from __future__ import annotations

from pathlib import Path

from gaitlab.stages.ingest import render_figures, run

DEMO = Path(__file__).resolve().parents[1] / "data" / "demo" / "walk.c3d"


def test_deferred_overview_equals_the_inline_one(tmp_path):
    inline = run(DEMO, tmp_path / "inline", figures=True)
    later = run(DEMO, tmp_path / "later")
    assert later["figures"] == [] and not (tmp_path / "later" / "ingest_overview.png").exists()
    figs = render_figures(tmp_path / "later")
    assert figs == inline["figures"]
    for name in ("ingest_overview.png", "results.json", "gaps.csv"):
        assert (tmp_path / "later" / name).read_bytes() == (tmp_path / "inline" / name).read_bytes(), name
    assert render_figures(tmp_path / "later") == figs  # listed once
