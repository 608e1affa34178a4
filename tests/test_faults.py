"""Faults (issue 9 §3): ``kill -9`` of ``gaitlab run`` and of a ``gaitlab batch`` worker.

After every kill nothing partial is visible under a final name, a rerun completes, and the
final outputs are byte-identical to an uninterrupted run (every file except
``provenance.json``, which holds timestamps).

The pipeline is a lighter copy of ``pipelines/demo.toml`` (the embedded demo walk through
ingest -> id -> phases -> report): four stages including the report, ~3 s of CPU instead of ~12 s,
so 20 kills fit in the test budget.  The ``gaitlab run`` processes are forked from a fork server
that has preloaded gaitlab's imports (:data:`PRELOAD`): each is still a separate process running
the console entry point ``gaitlab.cli.main`` and killed by SIGKILL, without paying ~1.5 s of
interpreter start and imports per kill.  The batch test uses real ``gaitlab batch`` subprocesses.
"""

from __future__ import annotations

import json
import os
import random
import shutil
import signal
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parent.parent
DEMO = ROOT / "data" / "demo" / "walk.c3d"
MANIFEST = ".gaitlab-stage.json"
#: Kills in the ``gaitlab run`` test (issue 9 §3: at least 20), split over two lanes.
N_KILLS = 20
SEED = 9

LIGHT = """
# lighter copy of pipelines/demo.toml (issue 9 §3 fault test): several stages incl. report
[pipeline]
name = "demo-light"

[inputs]
trial = "{trial}"

[stages.ingest]
input = "trial"

[stages.id]
input = "ingest"

[stages.phases]
input = "id"

[stages.report]
"""


def light_pipeline(directory: Path, trial: Path = DEMO) -> Path:
    directory.mkdir(parents=True, exist_ok=True)
    p = directory / "light.toml"
    p.write_text(LIGHT.format(trial=str(trial)))
    return p


def _env() -> dict[str, str]:
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONHASHSEED="0")
    env.setdefault("GAITLAB_DATA", "/nonexistent")
    return env


def gaitlab_cmd(*args: str) -> list[str]:
    return [sys.executable, "-m", "gaitlab", "-q", *args]


#: Modules a ``gaitlab run`` of the light pipeline imports; preloaded once in a fork server so each
#: killed or rerun process skips the ~1.5 s CPU of interpreter start and imports (test time only:
#: the process still runs the console entry point ``gaitlab.cli.main`` and dies by SIGKILL).
PRELOAD = ["gaitlab.cli", "gaitlab.cli.pipeline", "gaitlab.pipeline", "gaitlab.stages.ingest", "gaitlab.stages.id",
           "gaitlab.stages.phases", "gaitlab.stages.report", "gaitlab.io.c3d", "pandas", "matplotlib.pyplot"]


def _cli_in_child(args: list[str], log: str) -> None:  # runs in the forked process
    os.setsid()  # its own process group: the C3D reader child can be killed with it
    fd = os.open(log, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    os.dup2(fd, 2)
    os.dup2(fd, 1)
    from gaitlab.cli import main

    main(["-q", *args])


class Runner:
    """``gaitlab`` commands in processes forked from a preloaded fork server."""

    def __init__(self, logdir: Path):
        import multiprocessing

        self.ctx = multiprocessing.get_context("forkserver")
        self.ctx.set_forkserver_preload(PRELOAD)
        self.logdir = logdir
        self.n = 0
        self.lock = threading.Lock()

    def start(self, *args: str):
        with self.lock:
            self.n += 1
            log = self.logdir / f"run-{self.n}.log"
        p = self.ctx.Process(target=_cli_in_child, args=(list(args), str(log)))
        p.start()
        p.log = log
        return p

    def run(self, *args: str, timeout: float = 120.0) -> None:
        p = self.start(*args)
        p.join(timeout)
        assert p.exitcode == 0, f"gaitlab {' '.join(args)}: exit {p.exitcode}: {p.log.read_text()}"


def visible_files(out: Path) -> dict[str, Path]:
    """Files under final names: no path component starting with '.', except stage manifests."""
    files = {}
    for p in sorted(out.rglob("*")):
        rel = p.relative_to(out)
        hidden = any(part.startswith(".") for part in rel.parts)
        if p.is_file() and (not hidden or (len(rel.parts) == 2 and rel.name == MANIFEST
                                           and not rel.parts[0].startswith("."))):
            files[str(rel)] = p
    return files


def assert_complete(path: Path) -> None:
    """The file parses completely in its own format (a cut-off file fails)."""
    suffix = path.suffix.lower()
    if suffix == ".json":
        json.loads(path.read_text(encoding="utf-8"))
    elif suffix == ".csv":
        pd.read_csv(path)
    elif suffix == ".png":
        import matplotlib.image as mpimg

        img = mpimg.imread(path)
        assert img.ndim == 3 and img.shape[0] > 10, path
    elif suffix == ".npz":
        with np.load(path, allow_pickle=False) as z:
            for k in z.files:
                z[k]
    elif suffix == ".html":
        assert path.read_text(encoding="utf-8").rstrip().endswith("</html>"), path
    else:
        raise AssertionError(f"unexpected output {path}")


def assert_nothing_partial(out: Path, ref: Path) -> int:
    """Every file under a final name is complete and equal to the uninterrupted run's.

    Every visible stage folder has its manifest.  Returns the number of visible files.
    """
    files = visible_files(out)
    for rel, p in files.items():
        assert_complete(p)
        if rel != "provenance.json":
            assert p.read_bytes() == (ref / rel).read_bytes(), f"{rel} differs from the uninterrupted run"
    for d in out.iterdir():
        if d.is_dir() and not d.name.startswith("."):
            assert (d / MANIFEST).is_file(), f"stage folder {d.name} without its manifest"
    return len(files)


def assert_identical(out: Path, ref: Path) -> None:
    a, b = visible_files(out), visible_files(ref)
    assert sorted(a) == sorted(b)
    for rel in a:
        if rel != "provenance.json":
            assert a[rel].read_bytes() == b[rel].read_bytes(), rel
    leftovers = [p.name for p in out.iterdir() if p.name.startswith(".")]
    assert leftovers == [], f"leftovers of killed runs after the rerun: {leftovers}"


def _where(out: Path) -> str:
    """What the killed run was doing: the stage folder being built, else 'startup' / 'finishing'."""
    building = sorted(p.name.split(".tmp-")[0].lstrip(".") for p in out.glob(".*.tmp-*") if p.is_dir())
    if building:
        return building[0]
    return "finishing" if (out / "report").is_dir() else "startup/between stages"


def _kill_cycle(runner: Runner, pipe: Path, out: Path, ref: Path, delay: float, force: bool,
                target: str | None) -> dict:
    """Start ``gaitlab run``, SIGKILL it, check, rerun to completion, compare.

    The kill comes ``delay`` s after the start (``target`` None) or ``delay`` s after the folder of
    stage ``target`` starts being built (``.<target>.tmp-<pid>`` appears).
    """
    args = ["run", str(pipe), "-o", str(out)] + (["--force"] if force else [])
    proc = runner.start(*args)
    if target is not None:
        while proc.is_alive() and not any(p.is_dir() for p in out.glob(f".{target}.tmp-{proc.pid}")):
            time.sleep(0.005)
    time.sleep(delay)
    alive = proc.is_alive()
    where = _where(out) if alive else "after exit"
    if alive:
        os.kill(proc.pid, signal.SIGKILL)  # the kill -9 of the issue
    proc.join()
    try:  # and anything it started (the C3D reader child), by its process group id
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
    killed = alive and proc.exitcode == -signal.SIGKILL
    n_visible = assert_nothing_partial(out, ref) if out.exists() else 0
    runner.run("run", str(pipe), "-o", str(out))
    assert_identical(out, ref)
    return {"killed": killed, "where": where, "force": force, "visible": n_visible, "delay": delay}


def test_kill9_run_rerun_identical(tmp_path, monkeypatch):
    """20 seeded kills of ``gaitlab run``: 5 on an empty OUT, 15 during ``--force`` over a complete OUT.

    Expected after each: every visible file complete and byte-equal to the uninterrupted run,
    each stage folder with its manifest; the rerun exits 0 and leaves OUT byte-identical to
    the uninterrupted run (all files except provenance.json), with no leftovers.
    """
    monkeypatch.setenv("MPLBACKEND", "Agg")
    pipe = light_pipeline(tmp_path)
    ref = tmp_path / "ref"
    (tmp_path / "logs").mkdir()
    runner = Runner(tmp_path / "logs")
    runner.run("--version")  # starts the fork server (imports the preload) outside the timed run
    t0 = time.perf_counter()
    runner.run("run", str(pipe), "-o", str(ref))
    t_ref = time.perf_counter() - t0
    rng = random.Random(SEED)
    # a quarter of the kills on an empty OUT (a first run resumed), the others during --force over a
    # complete OUT; half at a random time of the run, half at a random moment inside a chosen stage
    targets = [None, "ingest", None, "id", None, "phases", None, "report"]
    plan = [(rng.uniform(0.05, 0.95) * t_ref if targets[i % 8] is None else rng.uniform(0.0, 0.25),
             i % 8 not in (0, 5), targets[i % 8]) for i in range(N_KILLS + 10)]
    lanes = [plan[0::2], plan[1::2]]
    lock = threading.Lock()
    log: list[dict] = []

    def lane(k: int) -> None:
        out = tmp_path / f"out{k}"
        for delay, force, target in lanes[k]:
            with lock:
                if sum(r["killed"] for r in log) >= N_KILLS:
                    return
            if not force:
                shutil.rmtree(out, ignore_errors=True)
            rec = _kill_cycle(runner, pipe, out, ref, delay, force, target)
            with lock:
                log.append(rec)

    with ThreadPoolExecutor(2) as ex:
        list(ex.map(lane, range(2)))
    kills = [r for r in log if r["killed"]]
    where = sorted({r["where"] for r in kills})
    counts = {w: sum(r["where"] == w for r in kills) for w in where}
    print(f"uninterrupted run {t_ref:.2f} s; {len(kills)} kills of {len(log)} attempts "
          f"({sum(r['force'] for r in kills)} during --force); landed in {counts}")
    assert len(kills) >= 20
    # the kills span the run: at least three different stages were being built when killed
    assert len([w for w in where if w in ("ingest", "id", "phases", "report")]) >= 3, where


def _descendants(pid: int) -> set[int]:
    """All processes below ``pid`` (psutil-free /proc scan)."""
    children: dict[int, list[int]] = {}
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
        except OSError:
            continue
        ppid = int(stat.rsplit(")", 1)[1].split()[1])
        children.setdefault(ppid, []).append(int(d.name))
    out, todo = set(), [pid]
    while todo:
        for c in children.get(todo.pop(), []):
            if c not in out:
                out.add(c)
                todo.append(c)
    return out


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="needs /proc")
def test_kill9_batch_worker(tmp_path):
    """``gaitlab batch`` over 3 trials on 2 workers; the worker running trial ``walk_a`` is killed mid-trial.

    The worker is the process whose pid names the stage folder being built
    (``walk_a/.<stage>.tmp-<pid>``), checked to be a descendant of the batch process.
    Expected: the batch exits 0 and reports every trial ok (Dask reschedules the lost task on
    the restarted worker); ``walk_a``'s folder is byte-identical to an uninterrupted
    ``gaitlab run`` of the same trial (except provenance.json), with no leftovers.
    """
    trials = tmp_path / "trials"
    trials.mkdir()
    for name in ("walk_a", "walk_b", "walk_c"):
        shutil.copy(DEMO, trials / f"{name}.c3d")
    pipe = light_pipeline(tmp_path, trials / "walk_a.c3d")
    ref = tmp_path / "ref"
    done = subprocess.run(gaitlab_cmd("run", str(pipe), "-o", str(ref)), env=_env(), capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    out = tmp_path / "batch"
    proc = subprocess.Popen(gaitlab_cmd("batch", str(pipe), "--trials", str(trials / "*.c3d"), "-o", str(out),
                                        "--workers", "2"), env=_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    rng = random.Random(SEED)
    victim, stage = None, None
    deadline = time.monotonic() + 120
    try:
        while victim is None and time.monotonic() < deadline and proc.poll() is None:
            building = sorted((out / "walk_a").glob(".*.tmp-*")) if (out / "walk_a").is_dir() else []
            stages = [p.name.split(".tmp-")[0].lstrip(".") for p in building]
            if "id" in stages or "phases" in stages:  # mid-trial: past ingest
                pid = int(building[0].name.rsplit("-", 1)[1])
                if pid in _descendants(proc.pid):
                    time.sleep(rng.uniform(0.0, 0.3))
                    os.kill(pid, signal.SIGKILL)
                    victim, stage = pid, stages[0]
            time.sleep(0.02)
        stdout, stderr = proc.communicate(timeout=180)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert victim is not None, "walk_a never reached a stage past ingest"
    print(f"killed worker {victim} while it was building walk_a/{stage}")
    assert proc.returncode == 0, stderr
    assert "3/3 trials ok" in stdout, stdout + stderr
    summary = pd.read_csv(out / "summary.csv")
    assert list(summary["status"]) == ["ok"] * 3
    assert_identical(out / "walk_a", ref)
    for name in ("walk_b", "walk_c"):
        assert (out / name / "report" / "report.html").is_file()
    assert [p.name for p in out.iterdir() if p.name.startswith(".")] == []


def test_leftovers_of_a_killed_run_are_removed(tmp_path):
    """Known answer: what a kill can leave in OUT (a stage folder being built, a replaced folder not
    yet deleted, atomic temporaries of results.json / provenance.json) is removed by the next run's
    cleanup; final files, stage folders and unrelated dot-files stay."""
    from gaitlab.pipeline import _remove_leftovers

    out = tmp_path / "out"
    (out / "ingest").mkdir(parents=True)
    (out / "ingest" / MANIFEST).write_text("{}")
    (out / "results.json").write_text("{}")
    (out / ".keep").write_text("user file")
    for d in (".id.tmp-123", ".ingest.old-456"):
        (out / d).mkdir()
        (out / d / "partial.csv").write_text("a,b\n1,")
    for f in (".results.json.k2j3h4.tmp", ".provenance.json.x9y8.tmp"):
        (out / f).write_text('{"half')
    _remove_leftovers(out)
    assert sorted(p.name for p in out.iterdir()) == [".keep", "ingest", "results.json"]
    assert (out / "ingest" / MANIFEST).is_file()
