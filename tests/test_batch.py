"""``gaitlab batch`` on a Dask LocalCluster of 2 workers: per-trial folders, summary, failures isolated."""

from __future__ import annotations

import shutil

import pandas as pd
import pytest

PIPE = """
[pipeline]
name = "batch-test"
[inputs]
trial = "placeholder.c3d"
[stages.ingest]
input = "trial"
[stages.phases]
input = "ingest"
[stages.report]
"""


@pytest.fixture
def trials(tmp_path, shared):
    src = [shared("btkdata", "PiG/PiG_Motion3_FF.c3d"), shared("btkdata", "c3d.org/sample09/PlugInC3D.c3d")]
    d = tmp_path / "trials"
    d.mkdir()
    for p in src:
        shutil.copy(p, d / p.name)
    (d / "broken.c3d").write_bytes(src[0].read_bytes()[:3000])  # cut inside the parameter section
    (tmp_path / "placeholder.c3d").write_bytes(src[0].read_bytes())
    pipe = tmp_path / "p.toml"
    pipe.write_text(PIPE)
    return pipe, d


def test_batch_local_cluster(trials, tmp_path):
    from gaitlab.batch import run_batch

    pipe, d = trials
    out = tmp_path / "out"
    rows = run_batch(str(pipe), str(d / "*.c3d"), out, workers=2)
    status = {r["trial"].rsplit("/", 1)[-1]: r["status"] for r in rows}
    assert status == {"PiG_Motion3_FF.c3d": "ok", "PlugInC3D.c3d": "ok", "broken.c3d": "failed"}
    broken = next(r for r in rows if r["status"] == "failed")
    assert "broken.c3d" in broken["error"] and "\n" not in broken["error"]
    summary = pd.read_csv(out / "summary.csv")
    assert len(summary) == 3 and set(summary["status"]) == {"ok", "failed"}
    for name in ("PiG_Motion3_FF", "PlugInC3D"):
        assert (out / name / "report" / "report.html").is_file()
        assert (out / name / "results.json").is_file()
    assert (out / "batch.html").is_file()
    # a second batch over the same trials is served from each trial's cache
    rows2 = run_batch(str(pipe), str(d / "*.c3d"), out, workers=2)
    assert all(r.get("stages_ran", 0) == 0 for r in rows2 if r["status"] == "ok")


def test_batch_no_match(tmp_path):
    from gaitlab.batch import expand_trials
    from gaitlab.errors import InputError

    with pytest.raises(InputError, match="matched no recording"):
        expand_trials(str(tmp_path / "*.c3d"))
