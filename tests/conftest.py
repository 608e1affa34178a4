"""Shared test fixtures: registry datasets resolved from GAITLAB_DATA, skipped when absent."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")

# Test modules import each other by bare name (tests/ is on sys.path in pytest's default
# import mode); the repo root is added too so `tests.<helper>` also resolves.
_ROOT = str(Path(__file__).resolve().parent.parent)
if _ROOT not in sys.path:
    sys.path.insert(0, _ROOT)


def shared_file(dataset: str, file: str) -> Path:
    """Path of a registry file, or skip the test with the reason."""
    from gaitlab import datasets
    from gaitlab.errors import DatasetMissing

    try:
        return datasets.path(dataset, file)
    except DatasetMissing as exc:
        pytest.skip(f"dataset {dataset}/{file} not available: {exc}")


@pytest.fixture
def shared():
    """``shared("btkdata", "PiG/PiG_Motion3_FF.c3d")`` -> Path (skips if missing)."""
    return shared_file


@pytest.fixture(autouse=True)
def _no_display(monkeypatch):
    monkeypatch.setenv("MPLBACKEND", "Agg")
    yield


def pytest_report_header(config):
    return f"GAITLAB_DATA={os.environ.get('GAITLAB_DATA', '(unset)')}"


# --- the corpus layer (tests/corpus/): the quick subset runs in ``make test``; the whole corpus only with
# GAITLAB_CORPUS=all (``make corpus``).  These hooks live here, not in tests/corpus/conftest.py: a second
# ``conftest`` module shadows this one for the tests that ``from conftest import shared_file``.


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "corpus: the whole real-trial corpus (make corpus; GAITLAB_CORPUS=all)")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if os.environ.get("GAITLAB_CORPUS", "").strip().lower() == "all":
        return
    skip = pytest.mark.skip(reason="whole corpus: run `make corpus` (sets GAITLAB_CORPUS=all)")
    for item in items:
        if item.get_closest_marker("corpus") is not None:
            item.add_marker(skip)


@pytest.fixture(scope="session")
def reference_runs(tmp_path_factory) -> tuple[Path, Path]:
    """``pipelines/reference.toml`` run twice (``gaitlab run`` subprocesses, :func:`pipeline_runs.two_runs`), once
    per session: test_determinism compares the two, test_results_schema validates the first.  The reference
    pipeline trains the echo ANNs and is the suite's longest job, so it runs once, not three times.

    Skipped when the reference datasets are not available (GAITLAB_DATA unset or a dataset missing).
    """
    from pipeline_runs import two_runs

    from gaitlab import pipeline as pl
    from gaitlab.errors import DatasetMissing

    reference = Path(_ROOT) / "pipelines" / "reference.toml"
    if not os.environ.get("GAITLAB_DATA"):
        pytest.skip("GAITLAB_DATA not set: the reference pipeline needs the real datasets")
    try:
        pl.load(reference)
    except DatasetMissing as exc:
        pytest.skip(f"reference datasets not available: {exc}")
    return two_runs(reference, tmp_path_factory.mktemp("reference"))
