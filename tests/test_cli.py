"""CLI: --help without heavy imports, info / ingest / data commands, exit codes, the reader dispatcher."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gaitlab.cli import main
from gaitlab.errors import InputError
from gaitlab.io.read import READERS, read_trial, sniff_format

ROOT = Path(__file__).resolve().parents[1]
C3D_FILES = [("btkdata", "PiG/PiG_Motion3_FF.c3d"), ("btkdata", "c3d.org/sample01/Eb015pi.c3d"),
             ("btkdata", "c3d.org/sample01/Eb015pr.c3d"), ("btkdata", "c3d.org/sample09/PlugInC3D.c3d"),
             ("btkdata", "c3d.org/sample10/type-2a.c3d"), ("btkdata", "c3d.org/sample10/type-4a.c3d"),
             ("btkdata", "others/Gait.c3d"), ("kineticstoolkit", "Qualisys.c3d")]


def run_cli(argv: list[str], capsys) -> tuple[int, str, str]:
    """Run gaitlab's console entry point in-process: (exit code, stdout, stderr)."""
    code = 0
    try:
        main(argv)
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else 1
    out = capsys.readouterr()
    return code, out.out, out.err


def test_help_imports_no_numpy():
    """`gaitlab --help` lists the commands and imports neither numpy nor ezc3d nor any subcommand module
    (checked in a fresh process): subcommands load lazily, which is what keeps its start-up within issue 15's
    0.2 s beyond the interpreter's (timed in bench/bench_pipeline.py, not here)."""
    code = ("import sys\nfrom gaitlab.cli import main\ntry:\n    main(['--help'])\nexcept SystemExit:\n    pass\n"
            "print('HEAVY', sorted(m for m in ('numpy', 'ezc3d', 'pinocchio', 'matplotlib') if m in sys.modules))\n"
            "print('SUB', sorted(m for m in sys.modules if m.startswith('gaitlab.cli.')))")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=60)
    assert r.returncode == 0, r.stderr
    assert "HEAVY []" in r.stdout
    assert "SUB []" in r.stdout
    for cmd in ("info", "ingest", "data"):
        assert cmd in r.stdout


def test_version(capsys):
    from gaitlab import __version__

    code, out, _ = run_cli(["--version"], capsys)
    assert code == 0 and __version__ in out


@pytest.mark.parametrize("ds,f", C3D_FILES, ids=[f.split("/")[-1] for _, f in C3D_FILES])
def test_info_json_keys(shared, capsys, ds, f):
    """`gaitlab info --json` prints one object with the issue's keys; values agree with the file
    (frames = header last - first + 1, point rate = POINT:RATE, read independently with ezc3d)."""
    import ezc3d

    p = shared(ds, f)
    code, out, err = run_cli(["info", str(p), "--json"], capsys)
    assert code == 0, err
    d = json.loads(out)
    for key in ("format", "point_rate", "frames", "markers", "analog_rate", "analog_channels", "force_plates",
                "events", "subject", "gaps"):
        assert key in d
    assert d["format"] == "c3d"
    raw = ezc3d.c3d(str(p))
    hdr = raw["header"]["points"]
    assert d["frames"] == hdr["last_frame"] - hdr["first_frame"] + 1
    assert d["point_rate"] == pytest.approx(float(raw["parameters"]["POINT"]["RATE"]["value"][0]))
    assert d["analog_channels"] == raw["data"]["analogs"].shape[1]
    assert d["force_plates"] == int(raw["parameters"]["FORCE_PLATFORM"]["USED"]["value"][0])
    assert set(d["subject"]) >= {"mass", "height"}
    for e in d["events"]:
        assert set(e) >= {"label", "side", "time"} and 0 <= e["time"] <= d["frames"] / d["point_rate"]
    assert set(d["gaps"]) == set(d["markers"])
    for g in d["gaps"].values():
        assert set(g) == {"count", "longest"} and 0 <= g["longest"] <= d["frames"]


def test_info_gaps_match_marker_nans(shared, capsys):
    """Gap counts in `info --json` equal the NaN runs of each marker (Eb015pi LFT1: first 25 frames missing,
    the longest gap in the file's own data as read by ezc3d with residual < 0)."""
    import ezc3d

    p = shared("btkdata", "c3d.org/sample01/Eb015pi.c3d")
    code, out, _ = run_cli(["info", str(p), "--json"], capsys)
    d = json.loads(out)
    raw = ezc3d.c3d(str(p))
    i = raw["parameters"]["POINT"]["LABELS"]["value"].index("LFT1")
    missing = raw["data"]["meta_points"]["residuals"][0, i] < 0
    runs = np.diff(np.concatenate([[0], missing.astype(int), [0]]))
    starts, stops = np.nonzero(runs == 1)[0], np.nonzero(runs == -1)[0]
    assert d["gaps"]["LFT1"] == {"count": len(starts), "longest": int((stops - starts).max())}


def test_info_human(shared, capsys):
    p = shared("btkdata", "PiG/PiG_Motion3_FF.c3d")
    code, out, _ = run_cli(["info", str(p)], capsys)
    assert code == 0
    assert "293 at 100 Hz" in out and "mass 74 kg, height 1.76 m" in out and "Foot Strike" in out


def test_ingest_writes_trial_dir(shared, capsys, tmp_path):
    """`gaitlab ingest FILE -o DIR --mass 80`: trial directory loads back equal to a direct read, results.json
    carries checks/warnings/figures/tables and passing plate consistency checks, the mass override is applied
    and warned about (file: 74 kg)."""
    from gaitlab.io.c3d import read_c3d
    from gaitlab.trial import Trial

    p = shared("btkdata", "PiG/PiG_Motion3_FF.c3d")
    out = tmp_path / "trial"
    code, _, err = run_cli(["ingest", str(p), "-o", str(out), "--mass", "80"], capsys)
    assert code == 0, err
    t = Trial.load(out)
    ref = read_c3d(p)
    assert t.subject.mass == 80.0 and t.subject.height == pytest.approx(1.76)
    for k in ref.markers:
        np.testing.assert_array_equal(t.markers[k], ref.markers[k])
    res = json.loads((out / "results.json").read_text())
    assert {"checks", "warnings", "figures", "tables"} <= set(res)
    assert res["checks"] == [], "no published number applies to ingest"
    assert any("overrides 74" in w for w in res["warnings"])
    cons = res["consistency_checks"]
    assert all(c["pass"] for c in cons) and len(cons) == 6  # 3 plates x (sign, COP on plate)
    for fig in res["figures"] + res["tables"]:
        assert (out / fig["file"]).stat().st_size > 0


def test_ingest_json_and_stage_same(shared, capsys, tmp_path):
    """The CLI prints the same dict the stage function returns (one `run` for CLI and pipeline)."""
    from gaitlab.stages.ingest import run

    p = shared("btkdata", "c3d.org/sample01/Eb015pr.c3d")
    code, out, _ = run_cli(["ingest", str(p), "-o", str(tmp_path / "a"), "--json"], capsys)
    assert code == 0
    res = run(p, tmp_path / "b")
    assert json.loads(out)["frames"] == res["frames"] == 450
    assert (tmp_path / "a" / "results.json").read_text() == (tmp_path / "b" / "results.json").read_text()


@pytest.mark.parametrize("argv,code,needle", [
    (["info", "/nonexistent/file.c3d"], 3, "/nonexistent/file.c3d: no such file"),
    (["info", "__TMP__/empty.c3d"], 3, "empty"),
    (["info", "__TMP__/notes.xyz"], 3, "unrecognised format"),
    (["info", "__TMP__/notes.xyz", "--format", "nope"], 3, "unknown format 'nope'"),
    (["ingest", "__TMP__/empty.c3d"], 2, "Missing option"),
    (["info"], 2, "Missing argument"),
    (["nosuchcommand"], 2, "No such command"),
])
def test_errors_one_line(capsys, tmp_path, argv, code, needle):
    """Bad input: exit 3, usage: exit 2; one stderr line starting `gaitlab: error:`, no traceback."""
    (tmp_path / "empty.c3d").write_bytes(b"")
    (tmp_path / "notes.xyz").write_text("hello\n")
    argv = [a.replace("__TMP__", str(tmp_path)) for a in argv]
    got, out, err = run_cli(argv, capsys)
    assert got == code, err
    assert err.startswith("gaitlab: error:") and needle in err and "Traceback" not in err
    if code == 3:
        assert len(err.strip().splitlines()) == 1


def test_ingest_bad_mass(shared, capsys, tmp_path):
    p = shared("btkdata", "c3d.org/sample01/Eb015pr.c3d")
    code, _, err = run_cli(["ingest", str(p), "-o", str(tmp_path / "x"), "--mass", "-5"], capsys)
    assert code == 3 and "mass" in err and "expected" in err
    assert not (tmp_path / "x").exists()


def test_data_commands(capsys, monkeypatch, tmp_path):
    """`data list --json` lists every registry dataset; `data path` fails cleanly without GAITLAB_DATA; `data
    verify` on an empty data directory reports missing files and exits 3."""
    from gaitlab import datasets

    code, out, _ = run_cli(["data", "list", "--json"], capsys)
    assert code == 0
    assert {r["name"] for r in json.loads(out)} == set(datasets.registry())
    monkeypatch.setenv("GAITLAB_DATA", "")
    code, _, err = run_cli(["data", "path", "btkdata"], capsys)
    assert code == 3 and "GAITLAB_DATA" in err
    monkeypatch.setenv("GAITLAB_DATA", str(tmp_path))
    code, out, err = run_cli(["data", "verify", "nolds"], capsys)
    assert code == 3 and "missing" in out
    code, _, err = run_cli(["data", "path", "nosuch"], capsys)
    assert code == 3 and "unknown dataset" in err


def test_data_path_resolves(shared, capsys):
    p = shared("btkdata", "PiG/PiG_Motion3_FF.c3d")
    code, out, _ = run_cli(["data", "path", "btkdata", "PiG/PiG_Motion3_FF.c3d"], capsys)
    assert code == 0 and Path(out.strip()) == p


# ------------------------------------------------------------------ dispatcher
@pytest.mark.parametrize("ds,f,fmt", [
    ("btkdata", "PiG/PiG_Motion3_FF.c3d", "c3d"),
    ("bmc", "walk1.trc", "cortex"),
    ("opensim", "gait2354/subject01_walk1.trc", "trc"),
    ("gaitanalysistoolkit", "leg2d_rawdata.txt", "leg2d"),
    ("bmc", "WinterTableA1.txt", "winter"),
    ("bmc", "wn35b.txt", "winter"),
    ("gaitmap", "mocap_sample.csv", "gaitmap_mocap"),
    ("bmc", "BiomecII2018_gait_n.txt", "biomec"),
    ("xsens_opensense", "MT_012005D6_009-001_00B421E6.txt", "xsens"),
    ("xsens_ipol", "2-1_lf.txt", "xsens"),
    ("gaitkit", "example_healthy.json", "gaitkit"),
])
def test_sniff_real_files(shared, ds, f, fmt):
    """Each real file is routed to its reader by extension and first bytes (facts: MANIFEST headers)."""
    assert sniff_format(shared(ds, f)) == fmt


def test_sniff_c3d_with_wrong_extension(shared, tmp_path):
    """A C3D renamed .dat is still recognised from its header bytes; a trial directory is 'trial'."""
    p = tmp_path / "renamed.dat"
    p.write_bytes(shared("btkdata", "c3d.org/sample01/Eb015pr.c3d").read_bytes())
    assert sniff_format(p) == "c3d"
    t = read_trial(p)
    assert t.n_frames == 450
    t.save(tmp_path / "tdir")
    assert sniff_format(tmp_path / "tdir") == "trial"
    assert read_trial(tmp_path / "tdir").n_frames == 450


def test_unknown_format_lists_supported(tmp_path):
    p = tmp_path / "x.bin"
    p.write_bytes(b"\x00\x01")
    with pytest.raises(InputError) as exc:
        read_trial(p)
    for name in READERS:
        assert name in str(exc.value)


def test_missing_reader_module_is_input_error(tmp_path, monkeypatch):
    """A reader module that cannot be imported becomes InputError('reader for ... not available')."""
    import gaitlab.io.read as rd

    monkeypatch.setitem(rd.READERS, "mvnx", ("gaitlab.io.no_such_module", "read_mvnx", "Xsens MVN XML export"))
    p = tmp_path / "a.mvnx"
    p.write_text("<mvnx/>")
    with pytest.raises(InputError, match="reader for Xsens MVN XML export not available"):
        read_trial(p)


def test_format_override(shared):
    """--format c3d reads a C3D whatever its name; --format for a wrong reader gives that reader's InputError."""
    p = shared("btkdata", "c3d.org/sample01/Eb015pr.c3d")
    assert read_trial(p, format="C3D").n_frames == 450
    with pytest.raises(InputError):
        read_trial(shared("bmc", "WinterTableA1.txt"), format="c3d")


# ------------------------------------------------------------------------------- start-up and vocabulary
def _params(command: list[str], argv: list[str]) -> tuple[dict, str]:
    """Parameters click parses for ``gaitlab COMMAND ARGV`` (not run), and what it printed on stderr."""
    import contextlib
    import io

    import click

    from gaitlab.cli import cli, options

    options._warned.clear()
    cmd: click.Command = cli
    ctx = click.Context(cli, info_name="gaitlab", **cli.context_settings)  # click caches the help option per command
    for name in command:
        assert isinstance(cmd, click.Group)
        cmd = cmd.get_command(ctx, name)
        ctx = click.Context(cmd, info_name=name, parent=ctx)
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        params = cmd.make_context(command[-1], list(argv), parent=ctx.parent).params
    return params, err.getvalue()


OUT_COMMANDS = [(["run"], ["p.toml"]), (["batch"], ["p.toml", "--trials", "*.c3d"]), (["ingest"], ["f.c3d"]),
                (["prosthesis", "avspa"], []), (["prosthesis", "sea"], []), (["prosthesis", "admittance"], [])]


@pytest.mark.parametrize(("command", "rest"), OUT_COMMANDS, ids=[" ".join(c) for c, _ in OUT_COMMANDS])
def test_out_option_on_every_writing_command(command, rest):
    """-o / --out everywhere; the old --outdir / --output accepted with a one-line deprecation note."""
    params, err = _params(command, [*rest, "-o", "d1"])
    assert params["out"] == "d1" and err == ""
    for old in ("--outdir", "--output"):
        params, err = _params(command, [*rest, old, "d2"])
        assert params["out"] == "d2"
        assert err.startswith(f"gaitlab: warning: {old} is deprecated; use -o/--out") and err.count("\n") == 1


def test_data_fetch_out_and_old_dest():
    assert _params(["data", "fetch"], ["btkdata", "-o", "d"])[0]["out"] == "d"
    params, err = _params(["data", "fetch"], ["btkdata", "--dest", "d"])
    assert params["out"] == "d" and "--dest is deprecated; use -o/--out" in err
    assert _params(["data", "fetch"], ["btkdata"])[0]["out"] is None


@pytest.mark.parametrize("model", ["avspa", "sea", "admittance"])
def test_prosthesis_side_long_names(model):
    assert _params(["prosthesis", model], ["-o", "d"])[0]["side"] == "right"
    assert _params(["prosthesis", model], ["-o", "d", "--side", "left"]) == ({**_params(
        ["prosthesis", model], ["-o", "d"])[0], "side": "left"}, "")
    params, err = _params(["prosthesis", model], ["-o", "d", "--side", "l"])
    assert params["side"] == "left" and "--side l is deprecated; use --side left" in err


def test_prosthesis_stage_accepts_both_side_spellings(tmp_path):
    """The stage takes left / right (and the older l / r); anything else is a one-line InputError."""
    from gaitlab.stages import prosthesis

    with pytest.raises(InputError, match="side 'up'; expected left or right"):
        prosthesis.run(None, tmp_path, model="sea", side="up")
    assert prosthesis.SIDES["left"] == prosthesis.SIDES["l"] == "l"
    assert prosthesis.SIDES["right"] == prosthesis.SIDES["r"] == "r"


def test_cli_reference_is_current():
    """docs/cli.md is what `python -m gaitlab.cli.reference docs/cli.md` generates from the commands."""
    from gaitlab.cli.reference import markdown

    assert (ROOT / "docs" / "cli.md").read_text(encoding="utf-8") == markdown(), \
        "docs/cli.md is stale: run `python -m gaitlab.cli.reference docs/cli.md` (make docs)"


def test_corpus_does_not_import_the_cli():
    """Review 2 #3: gaitlab.corpus (a library module) takes info_dict from gaitlab.io.read, not from the CLI, so
    importing it loads neither click nor gaitlab.cli."""
    import subprocess
    import sys

    code = ("import sys, gaitlab.corpus; "
            "print(sorted(m for m in sys.modules if m == 'click' or m.startswith('gaitlab.cli')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
