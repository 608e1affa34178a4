"""Pipeline frame: loading / validation, caching, partial reruns, atomic stage folders."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from gaitlab import pipeline as pl
from gaitlab.errors import InputError
from gaitlab.io.atomic import write_json
from gaitlab.results import StageResult
from gaitlab.results.id import IDResult
from gaitlab.results.ingest import IngestResult
from gaitlab.results.phases import PhasesResult

CALLS: list[str] = []


def _fake_result(kind: str, input: str, value: float, other) -> StageResult:
    """A schema-valid result of ``kind`` (the real result class) carrying ``value`` as its one check's
    ``measured`` and ``other`` in a string field."""
    check = {"name": "v", "measured": value, "published": 2.0, "unit": "1", "tolerance": 0.0,
             "pass": value == 2.0, "source": "test"}
    note = [str(other)] if other else []
    if kind == "ingest":
        return IngestResult(input=input, sha256_=None, format_="txt", frames_=1, point_rate_=1.0, duration_s_=value,
                            markers_=[], force_plates_=0, events_=[], gaps_={}, subject_={"mass": None},
                            notes_=note, checks_=[check])
    if kind == "id":
        return IDResult(route="markers", input=input, mass_=value, frames_=1, cutoff_hz_=None, joints_={},
                        warnings_=note, checks_=[check])
    assert kind == "phases", kind
    return PhasesResult(input=input, events_from="auto", input_kind_="txt", events_method_=str(other),
                        sides_={}, agreement_={}, checks_=[check])


def _fake_stage(kind: str):
    def run(input, outdir, *, scale: float = 1.0, other=None, fail: bool = False, mass=None):
        CALLS.append(kind)
        if fail:
            (Path(outdir) / "partial.txt").write_text("half")
            raise RuntimeError("boom")
        src = Path(input)
        text = src.read_text() if src.is_file() else (src / "value.txt").read_text()
        value = float(text) * scale
        (Path(outdir) / "value.txt").write_text(f"{value}")
        res = _fake_result(kind, str(src), value, other)
        res.write(Path(outdir) / "results.json")
        return res.to_dict()

    return run


@pytest.fixture
def fake(monkeypatch):
    CALLS.clear()
    real = pl.stage_function

    def patched(kind):
        return real(kind) if kind == "report" else _fake_stage(kind)

    monkeypatch.setattr(pl, "stage_function", patched)
    monkeypatch.setattr(pl, "stage_signature", lambda kind: pl._signature_of(patched(kind)))
    return CALLS


def write_pipeline(tmp_path: Path, body: str) -> Path:
    (tmp_path / "x.txt").write_text("1.0")
    p = tmp_path / "p.toml"
    p.write_text(body)
    return p


BASIC = """
[pipeline]
name = "t"
[inputs]
x = "x.txt"
[stages.ingest]
input = "x"
scale = 2.0
[stages.id]
input = "ingest"
[stages.phases]
input = "id"
other = "@ingest"
[stages.report]
"""


def test_cache_and_partial_rerun(tmp_path, fake):
    p = write_pipeline(tmp_path, BASIC)
    out = tmp_path / "out"
    r1 = pl.run(p, out)
    assert [s.status for s in r1["stages"]] == ["ran"] * 4
    assert fake == ["ingest", "id", "phases"]
    first = (out / "results.json").read_bytes()
    fake.clear()
    r2 = pl.run(p, out)
    assert [s.status for s in r2["stages"]] == ["cached"] * 4
    assert fake == []
    assert (out / "results.json").read_bytes() == first
    # change an option of the middle stage: it and what depends on it rerun, not upstream
    p.write_text(BASIC.replace('[stages.id]\ninput = "ingest"', '[stages.id]\ninput = "ingest"\nscale = 3.0'))
    fake.clear()
    r3 = pl.run(p, out)
    assert {s.name: s.status for s in r3["stages"]} == {"ingest": "cached", "id": "ran", "phases": "ran",
                                                        "report": "ran"}
    assert json.loads((out / "id" / "results.json").read_text())["checks"][0]["measured"] == 6.0


def test_input_change_invalidates(tmp_path, fake):
    p = write_pipeline(tmp_path, BASIC)
    out = tmp_path / "out"
    pl.run(p, out)
    (tmp_path / "x.txt").write_text("2.0")
    fake.clear()
    r = pl.run(p, out)
    assert all(s.status == "ran" for s in r["stages"])


def test_failed_stage_leaves_no_partial_folder(tmp_path, fake):
    body = BASIC.replace('[stages.id]\ninput = "ingest"', '[stages.id]\ninput = "ingest"\nfail = true')
    p = write_pipeline(tmp_path, body)
    out = tmp_path / "out"
    with pytest.raises(RuntimeError):
        pl.run(p, out)
    assert (out / "ingest" / "results.json").is_file()
    assert not (out / "id").exists()
    assert not list(out.glob(".*tmp*"))


def test_only_and_force(tmp_path, fake):
    p = write_pipeline(tmp_path, BASIC)
    out = tmp_path / "out"
    with pytest.raises(InputError, match="upstream"):
        pl.run(p, out, only="id")
    pl.run(p, out)
    fake.clear()
    r = pl.run(p, out, only="id", force=True)
    assert {s.name: s.status for s in r["stages"]}["id"] == "ran"
    assert fake == ["id"]


@pytest.mark.parametrize("body, field", [
    ("[stages.nope]\n", "stages.nope.stage"),
    ("[inputs]\nx = 'x.txt'\n[stages.id]\ninput = 'y'\n", "stages.id.input"),
    ("[inputs]\nx = 'x.txt'\n[stages.id]\ninput = 'x'\nother = '@zz'\n", "stages.id.other"),
    ("[inputs]\nx = 'missing.txt'\n[stages.id]\ninput = 'x'\n", "inputs.x"),
    ("[stages.'../evil']\nstage = 'id'\n", "stages.../evil"),
    ("[pipeline]\nname = 'x'\n", "stages"),
    ("not toml = = =", None),
])
def test_bad_pipeline_files(tmp_path, body, field):
    p = write_pipeline(tmp_path, body)
    with pytest.raises(InputError) as ei:
        pl.load(p)
    if field:
        assert ei.value.field == field
    assert str(p) in ei.value.one_line()


def test_unknown_option_named(tmp_path, fake):
    p = write_pipeline(tmp_path, BASIC.replace("scale = 2.0", "scael = 2.0"))
    with pytest.raises(InputError) as ei:
        pl.run(p, tmp_path / "out")
    assert ei.value.field == "stages.ingest.scael" and "scale" in ei.value.message


def test_report_is_self_contained_and_escaped(tmp_path, fake):
    p = write_pipeline(tmp_path, BASIC)
    out = tmp_path / "out"
    pl.run(p, out)
    # a label from an input file that tries to inject script
    res = json.loads((out / "id" / "results.json").read_text())
    res["warnings"] = ["marker <script>alert(1)</script> has gaps"]
    write_json(out / "id" / "results.json", res)
    pl.run(p, out, only="report", force=True)
    html = (out / "report" / "report.html").read_text()
    assert "<script>" not in html and "&lt;script&gt;alert(1)&lt;/script&gt;" in html
    assert "http://" not in html and "https://" not in html
    assert html.count("class=pass>pass") == 3  # the three fake checks, each reproduced


@pytest.mark.parametrize("kind", pl.STAGE_ORDER)
def test_stage_signature_from_source_matches_import(kind):
    """The cache key is computed from the parameters read off each stage's source; they are the imported ones."""
    assert pl.stage_signature(kind) == pl._signature_of(pl.stage_function(kind))


@pytest.mark.parametrize("src, expected", [
    ("def run(input, outdir, *, a=1, b=(1, 2)) -> dict:\n    return {}\n", (("input", "outdir", "a", "b"), False)),
    ("def run(\n    input,\n    outdir,\n    **options: int,\n):\n    pass\n", (("input", "outdir", "options"), True)),
    ("@wrap\ndef run(input, outdir):\n    pass\n", None),                   # decorated: import instead
    ("def run(input, outdir):\n    pass\nrun = other\n", None),             # rebound
    ("from gaitlab.x import run\n", None),                                  # re-exported
])
def test_header_signature(src, expected):
    sig = pl._header_signature(src)
    assert (sig if sig is None else (sig.names, sig.accepts_any)) == expected


def test_cached_rerun_imports_no_numerics(tmp_path, fake):
    """A cached rerun decides from hashes, stage sources and manifests only: a fresh process imports no
    numpy / scipy / pandas / Pinocchio / matplotlib (issue 16 §2; the time is in bench/bench_pipeline.py)."""
    p = write_pipeline(tmp_path, "[inputs]\nx = 'x.txt'\n[stages.ingest]\ninput = 'x'\n[stages.id]\n"
                                 "input = 'ingest'\n[stages.report]\n")
    out = tmp_path / "out"
    pl.run(p, out)  # with the fake stages (no [subject]: their keys equal the real stages' keys)
    code = ("import sys, json; from gaitlab import pipeline as pl\n"
            "def refuse(kind): raise AssertionError('stage imported: ' + kind)\n"
            "pl.stage_function = refuse\n"
            f"r = pl.run({str(p)!r}, {str(out)!r})\n"
            "assert [s.status for s in r['stages']] == ['cached'] * 3, r\n"
            "print(json.dumps(sorted(m for m in ('numpy', 'scipy', 'pandas', 'pinocchio', 'matplotlib', 'ezc3d') "
            "if m in sys.modules)))\n")
    env = dict(os.environ, PYTHONPATH=str(Path(pl.__file__).resolve().parents[1]))
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout.strip().splitlines()[-1]) == []
    # the same through the CLI (`gaitlab run`): its command module imports nothing numeric either
    cli = code.replace(f"r = pl.run({str(p)!r}, {str(out)!r})\n"
                       "assert [s.status for s in r['stages']] == ['cached'] * 3, r\n",
                       "from gaitlab.cli import main\n"
                       f"try:\n    main(['run', {str(p)!r}, '-o', {str(out)!r}])\n"
                       "except SystemExit as e:\n    assert not e.code, e.code\n")
    assert cli != code
    proc = subprocess.run([sys.executable, "-c", cli], env=env, capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr
    assert "nothing changed" in proc.stdout
    assert json.loads(proc.stdout.strip().splitlines()[-1]) == []


def test_real_signature_wins_and_cache_stays_exact(tmp_path, monkeypatch):
    """When the imported ``run`` takes other parameters than its module's source says (a patched stage), the
    imported function's parameters decide the options and the key: the stage runs with its own option, a
    rerun is cached, a changed option reruns, and an option the function does not take is an InputError."""
    CALLS.clear()
    real = pl.stage_function
    monkeypatch.setattr(pl, "stage_function", lambda kind: real(kind) if kind == "report" else _fake_stage(kind))
    body = '[inputs]\nx = "x.txt"\n[stages.ingest]\ninput = "x"\nscale = {s}\n'
    p = write_pipeline(tmp_path, body.format(s=2.0))
    assert "scale" not in pl.stage_signature("ingest").names  # the real ingest stage has no 'scale'
    out = tmp_path / "out"
    first = pl.run(p, out)
    assert [r.status for r in first["stages"]] == ["ran"] and CALLS == ["ingest"]
    assert (out / "ingest" / "value.txt").read_text() == "2.0"
    again = pl.run(p, out)
    assert [r.status for r in again["stages"]] == ["cached"] and CALLS == ["ingest"]
    assert again["stages"][0].key == first["stages"][0].key
    p.write_text(body.format(s=3.0))
    third = pl.run(p, out)
    assert [r.status for r in third["stages"]] == ["ran"] and third["stages"][0].key != first["stages"][0].key
    assert (out / "ingest" / "value.txt").read_text() == "3.0"
    p.write_text(body.format(s=3.0) + "nonsense = 1\n")
    with pytest.raises(InputError, match="nonsense"):
        pl.run(p, out)


def test_stage_result_not_matching_its_schema_names_the_file(tmp_path, fake):
    """The pipeline reads every stage's results.json through its kind's result class: one that does not match
    docs/results.schema.json (here an id result without its required ``joints``) is an InputError naming the
    file and the key, not a silently gathered dict."""
    p = write_pipeline(tmp_path, BASIC)
    out = tmp_path / "out"
    pl.run(p, out)
    rj = out / "id" / "results.json"
    res = json.loads(rj.read_text())
    del res["joints"]
    write_json(rj, res)
    with pytest.raises(InputError) as ei:
        pl.run(p, out)  # the id stage is cached: its folder is read, not rewritten
    assert ei.value.path == rj and "'joints'" in ei.value.message and "id results.json" in ei.value.message
    assert "\n" not in ei.value.one_line()
