"""Pipelines run as a user runs them (``gaitlab run`` in a subprocess), for the determinism and schema tests."""

from __future__ import annotations

import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path


def _run(pipeline: Path, out: Path, cwd: Path, hashseed: str, blas_threads: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONHASHSEED=hashseed, OPENBLAS_NUM_THREADS=blas_threads,
               OMP_NUM_THREADS=blas_threads, MKL_NUM_THREADS=blas_threads)
    cwd.mkdir(parents=True, exist_ok=True)
    return subprocess.run([sys.executable, "-m", "gaitlab", "-q", "run", str(pipeline), "-o", str(out)],
                          cwd=cwd, env=env, capture_output=True, text=True, timeout=600)


def two_runs(pipeline: Path, tmp_path: Path) -> tuple[Path, Path]:
    """The pipeline run twice, concurrently, into two folders under different conditions."""
    a, b = tmp_path / "first" / "out", tmp_path / "second-run" / "elsewhere"
    jobs = [(pipeline, a, tmp_path / "cwd1", "1", "1"), (pipeline, b, tmp_path / "cwd2", "4242", "2")]
    with ThreadPoolExecutor(2) as ex:
        for res in ex.map(lambda j: _run(*j), jobs):
            assert res.returncode == 0, res.stderr
    return a, b
