"""gaitlab.allocator: the glibc thresholds are applied by the entry points only, once, and can be turned off."""

from __future__ import annotations

import subprocess
import sys

import pytest

CODE = "from gaitlab.allocator import tune_allocator; print(tune_allocator(), tune_allocator())"


def _run(env_value: str | None) -> str:
    import os

    env = {k: v for k, v in os.environ.items() if k != "GAITLAB_MALLOC_TUNING"}
    if env_value is not None:
        env["GAITLAB_MALLOC_TUNING"] = env_value
    return subprocess.run([sys.executable, "-c", CODE], capture_output=True, text=True, env=env, check=True,
                          timeout=60).stdout.strip()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc mallopt: Linux only")
def test_applied_once_and_idempotent():
    import ctypes.util

    if not ctypes.util.find_library("c"):
        pytest.skip("no C library found by ctypes")
    assert _run(None) == "True True"


def test_opt_out():
    assert _run("0") == "False False"


def test_importing_gaitlab_does_not_tune():
    out = subprocess.run([sys.executable, "-c", "import gaitlab, gaitlab.allocator as a; print(a._done)"],
                         capture_output=True, text=True, check=True, timeout=60).stdout.strip()
    assert out == "None"
