"""Fuzzing the readers in the normal test run (issue 9 §1): >= 500 seeded cases over every reader.

The battery itself is :mod:`tests.fuzz` (``make fuzz`` runs 10,000 cases).  Here each reader gets
:data:`CASES_PER_READER` cases of seed 0, run in this process under the per-case budget (CPU time,
peak RSS, SIGALRM hang guard, capped address space), plus a small sample through the real
``gaitlab info`` command in subprocesses to check the one-line ``gaitlab: error:`` / exit 3 contract.

Cases the battery finds crashing are listed in :data:`KNOWN_FAILURES` while open and run as strict
expected failures (XPASS turns the suite red once the reader is fixed, so the entry is removed).
Cases that crashed once and were fixed are kept in :data:`FIXED_CASES` as regression tests.
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests import fuzz
from tests.fuzz import READERS, available_seeds, run_case

#: Cases per reader with seed 0; x the number of readers (20) gives 520 in-process cases.
CASES_PER_READER = 26
SEED = 0

#: (reader, case) of seed 0 -> what crashes, found by this battery, reported to the owner.
KNOWN_FAILURES: dict[tuple[str, int], str] = {
    # empty: the 13 crash signatures of the first 10k run (docs/hardening.md section 3) are fixed and each has
    # a regression test in its reader's test file; add a (reader, case) here only while a new one is open.
}


#: (reader, case) of seed 0 that crashed a reader in the first 10k run (docs/hardening.md section 3, signatures
#: 1-13) -> where it crashed.  All are fixed; each must stay a correct read or a clean GaitlabError.
FIXED_CASES: dict[tuple[str, int], str] = {
    ("mvnx", 8): "mvnx: unknown encoding in the XML declaration -> LookupError (now gaitlab.io.xml.parse_xml)",
    ("mvnx", 8247): "mvnx: contactDefinition/@index '1e400' -> int() ValueError",
    ("osim", 4045): "osim.read_osim: unknown XML encoding -> LookupError",
    ("id_setup", 14): "osim.read_id_setup: unknown XML encoding -> LookupError",
    ("xsens", 1368): "xsens.read_mtmanager: 'Infinity' / '1e400' cells returned as +-inf",
    ("xsens", 7892): "xsens.read_mtmanager: swapped header leaves PacketCounter empty -> KeyError",
    ("gaitmap_events", 2894): "tables.read_gaitmap_events: index 1e23 -> int64 overflow",
    ("dflow", 6): "tables.read_vertical_grf: Fz 1e308 -> np.interp gives +-inf",
    ("trc", 7321): "opensim.read_trc: NumFrames/NumMarkers -inf -> OverflowError",
    ("pipeline", 599): "pipeline.load: stage input that is an array / table -> TypeError",
    ("pipeline", 7299): "pipeline.load: subject = [1] -> TypeError from dict()",
    ("pipeline", 7839): "pipeline._resolve_input: NUL in an input path -> ValueError",
    ("pipeline", 31): "datasets.path: file = [...] -> TypeError",
}


def _needs(reader: str) -> None:
    if not available_seeds(reader):
        pytest.skip(f"no seed file for {reader} (GAITLAB_DATA unset or dataset missing)")


def _fmt(results: list[fuzz.CaseResult]) -> str:
    return "\n".join(f"{r.key} [{r.source}: {'; '.join(r.mutations)}] -> {r.detail} at {r.where}\n{r.traceback}"
                     for r in results)


@pytest.mark.parametrize("reader", sorted(READERS))
def test_reader_survives_battery(reader, tmp_path):
    """Every case of seed 0 (except the listed known failures) is a correct read or a clean GaitlabError,
    within 2 s CPU and 1 GB peak RSS.  The battery must also provoke errors (else it tests nothing).
    Case keys pick among all of a reader's seeds, so the known failures only apply with every seed present."""
    _needs(reader)
    if len(available_seeds(reader)) < len(READERS[reader].seeds):
        pytest.skip(f"not every seed file of {reader} is available (GAITLAB_DATA); the cases would differ")
    results = [run_case(reader, c, SEED, tmp_path) for c in range(CASES_PER_READER)
               if (reader, c) not in KNOWN_FAILURES]
    bad = [r for r in results if r.outcome == "FAILURE"]
    assert not bad, f"{len(bad)} failing cases:\n{_fmt(bad)}"
    assert sum(r.outcome == "error" for r in results) >= len(results) // 4


def test_battery_size():
    """Issue 9 §1: at least 500 cases in the normal test run (readers with seed files x cases per reader)."""
    live = [r for r in READERS if available_seeds(r)]
    if len(live) < len(READERS):
        pytest.skip(f"only {len(live)} of {len(READERS)} readers have seed files here")
    assert CASES_PER_READER * len(live) >= 500


def _known():
    return [pytest.param(r, c, id=f"{r}-{c}", marks=pytest.mark.xfail(strict=True, reason=why))
            for (r, c), why in sorted(KNOWN_FAILURES.items())]


@pytest.mark.parametrize("reader,case", _known())
def test_known_failure(reader, case, tmp_path):
    """A crash found by the battery (see KNOWN_FAILURES): passes -- and so XPASSes strictly -- once fixed."""
    if len(available_seeds(reader)) < len(READERS[reader].seeds):  # the case key picks among all seeds
        pytest.skip(f"not every seed file of {reader} is available here; the case would differ")
    r = run_case(reader, case, SEED, tmp_path)
    assert r.outcome != "FAILURE", f"{r.detail} at {r.where}"


@pytest.mark.parametrize("reader,case", sorted(FIXED_CASES), ids=[f"{r}-{c}" for r, c in sorted(FIXED_CASES)])
def test_fixed_case_stays_fixed(reader, case, tmp_path):
    """Regression: a case that once crashed its reader (FIXED_CASES) is now a correct read or a clean error."""
    if len(available_seeds(reader)) < len(READERS[reader].seeds):  # the case key picks among all seeds
        pytest.skip(f"not every seed file of {reader} is available here; the case would differ")
    r = run_case(reader, case, SEED, tmp_path)
    assert r.outcome != "FAILURE", f"{FIXED_CASES[(reader, case)]}: {r.detail} at {r.where}\n{r.traceback}"


@pytest.mark.parametrize("reader", sorted(READERS))
def test_unmutated_seeds_are_correct_reads(reader):
    """Control for the result checks: every seed file, unmutated, is a correct read (so a 'garbage' verdict
    on a mutant is about the mutation, not an over-strict check)."""
    _needs(reader)
    for s in available_seeds(reader):
        comps = [fuzz._registry_path(d, f) for d, f in s.companions]
        with fuzz.budget():
            obj = READERS[reader].call(fuzz.seed_path(s), comps)
            fuzz.check_result(obj)


# ============================================================================ the harness itself
def test_cases_are_deterministic():
    """Same (seed, reader, case) -> same seed file, same bytes, same mutation list; other cases differ."""
    _needs("trc")
    a = fuzz.case_input("trc", 5, 0)
    b = fuzz.case_input("trc", 5, 0)
    assert a[0] == b[0] and a[1] == b[1] and a[2] == b[2]
    others = {fuzz.case_input("trc", c, 0)[1] for c in range(6, 16)} | {fuzz.case_input("trc", 5, 1)[1]}
    assert a[1] not in others and len(others) >= 9


def test_plan_spreads_cases_over_readers():
    """Case i goes to reader i mod R; a fixed reader takes every case."""
    names = [n for n in READERS if available_seeds(n)]
    jobs = fuzz.plan(3 * len(names))
    assert [r for r, _ in jobs[: len(names)]] == names
    assert {r for r, _ in jobs} == set(names)
    assert fuzz.plan(4, "xsens") == [("xsens", i) for i in range(4)]


def test_mutations_known_answers():
    """Known answers of individual mutations on small inputs."""
    import random

    rng = random.Random(1)
    data = b"name\tx\ty\n1\t2.5\t3\n4\t5\t6\n"
    cut, what = fuzz.op_truncate(rng, data)
    assert data.startswith(cut) and len(cut) < len(data) and "truncate" in what
    nums = b"1 2.5\n3 4\n5 6e3\n"
    out, what = fuzz.op_numeric(random.Random(3), nums)
    assert out != nums and "numbers" in what and len(out.splitlines()) == 3
    bomb, what = fuzz.op_xml_entities(random.Random(0), b'<?xml version="1.0"?>\n<mvnx><a>1</a></mvnx>')
    assert b"<!DOCTYPE mvnx" in bomb and bomb.index(b"<!DOCTYPE") > bomb.index(b"?>")
    lines, _ = fuzz.op_lines(random.Random(2), data)
    assert lines != data
    assert fuzz._header_count(fuzz._lines(data)) == 1


def test_c3d_parameter_walk_finds_records(tmp_path):
    """On a C3D written by gaitlab.io.c3d.write_c3d, the parameter walk used by the C3D mutations finds the
    POINT group and its USED / RATE / LABELS parameters at the offsets the C3D format defines."""
    from gaitlab.io.c3d import write_c3d
    from gaitlab.trial import Trial

    t = np.arange(50) / 100.0
    tr = Trial(point_rate=100.0, markers={"A": np.column_stack([t, 0 * t, 1 + 0 * t])})
    data = write_c3d(tr, tmp_path / "a.c3d").read_bytes()
    names = {bytes(data[o + 2:o + 2 + n]).decode() for o, n, g in fuzz._c3d_param_records(data)}
    assert {"POINT", "USED", "RATE", "LABELS"} <= names
    regions = fuzz._c3d_regions(data)
    assert regions["header"] == (0, 512) and regions["parameters"][0] == (data[0] - 1) * 512


def test_budget_measures_and_stops():
    """The budget sees a 300 MB allocation in the peak RSS, turns a 4 GB allocation into MemoryError (capped
    address space), and stops a busy loop with Hang after the wall-clock guard."""
    before = resource.getrlimit(resource.RLIMIT_AS)
    with fuzz.budget() as m:
        a = np.ones(300 * 2**20 // 8)
        a[::4096] = 2.0
        del a
    assert m.peak_rss >= 300 * 2**20
    with pytest.raises(MemoryError), fuzz.budget():
        np.ones(4 * 2**30 // 8)
    with pytest.raises(fuzz.Hang), fuzz.budget(hard_wall_s=0.2):
        while True:
            pass
    assert resource.getrlimit(resource.RLIMIT_AS) == before  # the cap is lifted after each case


def test_classification(monkeypatch, tmp_path):
    """run_case classifies: InputError -> error; any other exception, or a Trial holding inf -> FAILURE."""
    from gaitlab.errors import InputError
    from gaitlab.trial import Trial

    _needs("winter")
    base = READERS["winter"]

    def raising(exc):
        def call(p, comps):
            raise exc
        return call

    def inf_trial(p, comps):
        return Trial(point_rate=100.0, markers={"A": np.array([[0.0, 0.0, np.inf]])})

    for call, outcome, word in ((raising(InputError("f", "bad; expected good")), "error", "bad"),
                                (raising(KeyError("k")), "FAILURE", "KeyError"),
                                (inf_trial, "FAILURE", "inf")):
        monkeypatch.setitem(READERS, "winter", fuzz.Reader("winter", base.kind, base.seeds, call))
        r = run_case("winter", 0, 0, tmp_path)
        assert r.outcome == outcome and word in r.detail, r


# ============================================================================ through the CLI
#: Readers reachable through ``gaitlab info`` (the read_trial dispatcher) and the cases sampled.
CLI_SAMPLE = [("c3d", 1000), ("c3d", 1001), ("trc", 1000), ("mvnx", 1000), ("xsens", 1000), ("leg2d", 1000),
              ("winter", 1000), ("biomec", 1000), ("gaitkit", 1000), ("gaitmap_mocap", 1000),
              ("cortex_forces", 1000), ("c3d", 1002)]


def test_cli_info_contract(tmp_path):
    """A sample of mutants through the real ``gaitlab info`` (subprocesses, 4 at a time): exit 0 with output,
    or exit 3 with exactly one stderr line starting ``gaitlab: error:`` and no traceback; the children's
    peak RSS (RUSAGE_CHILDREN) stays under 1 GB."""
    sample = [(r, c) for r, c in CLI_SAMPLE if available_seeds(r)]
    if not sample:
        pytest.skip("no seed files (GAITLAB_DATA unset)")
    env = dict(os.environ, MPLBACKEND="Agg")
    env.pop("GAITLAB_DEBUG", None)
    files = []
    for reader, case in sample:
        s, data, done = fuzz.case_input(reader, case, SEED)
        d = tmp_path / f"{reader}-{case}"
        d.mkdir()
        f = d / Path(s.file).name
        f.write_bytes(data)
        for ds, comp in s.companions:  # cortex: the real .trc beside the mutated .forces, as a symlink
            (d / Path(comp).name).symlink_to(fuzz._registry_path(ds, comp))
        target = d / Path(s.companions[0][1]).name if reader == "cortex_forces" else f
        files.append((reader, case, done, target))
    outcomes = []
    for i in range(0, len(files), 4):
        procs = [(x, subprocess.Popen([sys.executable, "-m", "gaitlab", "info", str(x[3])], cwd=fuzz.ROOT,
                                      env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True))
                 for x in files[i:i + 4]]
        for (reader, case, done, _), p in procs:
            out, err = p.communicate(timeout=120)
            what = f"{reader} case {case} ({'; '.join(done)}): exit {p.returncode}, stderr {err!r}"
            assert p.returncode in (0, 3), what
            assert "Traceback" not in err, what
            if p.returncode == 3:
                lines = err.strip().splitlines()
                assert len(lines) == 1 and lines[0].startswith("gaitlab: error: "), what
            else:
                assert out.strip(), what
            outcomes.append(p.returncode)
    assert resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024 < fuzz.BUDGET_BYTES
    assert 3 in outcomes
