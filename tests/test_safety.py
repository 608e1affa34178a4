"""Safety checks (issue 9 §5): no code from data, no XML entity expansion, no path escape, escaped reports.

(a) An AST scan of every module under ``gaitlab/`` (comments and strings do not count) for
    ``pickle`` / ``marshal`` / ``shelve`` / ``dill`` imports, ``eval`` / ``exec`` calls, ``yaml.load``
    without a safe loader, ``np.load(..., allow_pickle=True)`` and ``pandas.read_pickle``.
(b) The same scan for XML parsing outside defusedxml (``xml.etree`` / ``minidom`` / ``sax`` / ``expat``
    / ``lxml`` parse calls), then a billion-laughs file and an external-entity file fed to every XML
    reader: each must be a clean InputError, fast, without the entity's content leaking.
(c) Pipeline files: stage names with ``..``, ``/``, ``\\``, absolute paths or control characters are
    refused by :func:`gaitlab.pipeline.load`; a run writes only under its output directory.
(d) A C3D whose marker label and subject name are ``<script>alert(1)</script>`` goes through
    ``gaitlab ingest`` (the real CLI) and the report builder: the HTML holds the escaped text only.
"""

from __future__ import annotations

import ast
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from gaitlab.errors import InputError

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "gaitlab"
MODULES = sorted(PACKAGE.rglob("*.py"))
XSS = "<script>alert(1)</script>"
XSS_ESCAPED = "&lt;script&gt;alert(1)&lt;/script&gt;"

#: Modules whose use of a forbidden construct is known and reported to their owner.  Each entry is
#: an expected failure (strict): the test turns red when the owner fixes it, so the mark is removed.
KNOWN_UNSAFE: dict[str, str] = {}


# ============================================================================ (a) + (b): AST scan
FORBIDDEN_MODULES = {"pickle", "cPickle", "_pickle", "marshal", "shelve", "dill", "cloudpickle", "joblib"}
#: XML modules whose parsers expand entities / fetch external resources.
UNSAFE_XML_MODULES = ("xml.dom.minidom", "xml.dom.pulldom", "xml.dom.expatbuilder", "xml.sax", "xml.parsers.expat",
                      "lxml")
#: Parsing entry points of xml.etree (building / writing XML with it is fine).
ETREE_PARSERS = {"parse", "fromstring", "fromstringlist", "XML", "XMLID", "iterparse", "XMLParser", "XMLPullParser"}


def _dotted(node: ast.AST) -> str | None:
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        base = _dotted(node.value)
        return f"{base}.{node.attr}" if base else None
    return None


def scan_source(source: str, filename: str = "<src>") -> list[str]:
    """Forbidden constructs in ``source`` as ``"line: what"`` strings (comments / strings ignored)."""
    tree = ast.parse(source, filename)
    aliases: dict[str, str] = {}  # local name -> full dotted module / object name
    found: list[str] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                aliases[a.asname or a.name.split(".")[0]] = a.name if a.asname else a.name.split(".")[0]
                top = a.name.split(".")[0]
                if top in FORBIDDEN_MODULES:
                    found.append(f"{node.lineno}: import {a.name}")
                if any(a.name == m or a.name.startswith(m + ".") for m in UNSAFE_XML_MODULES):
                    found.append(f"{node.lineno}: import {a.name} (XML parser without defusedxml)")
        elif isinstance(node, ast.ImportFrom):
            mod = node.module or ""
            for a in node.names:
                aliases[a.asname or a.name] = f"{mod}.{a.name}"
                if mod.split(".")[0] in FORBIDDEN_MODULES:
                    found.append(f"{node.lineno}: from {mod} import {a.name}")
                if any(mod == m or mod.startswith(m + ".") for m in UNSAFE_XML_MODULES) or (
                        mod == "xml.dom" and a.name in ("minidom", "pulldom")) or (mod == "xml" and a.name == "sax"):
                    found.append(f"{node.lineno}: from {mod} import {a.name} (XML parser without defusedxml)")
                if mod == "xml.etree.ElementTree" and a.name in ETREE_PARSERS:
                    found.append(f"{node.lineno}: from {mod} import {a.name} (parse without defusedxml)")
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call):
            continue
        name = _dotted(node.func)
        if name is None:
            continue
        head, _, rest = name.partition(".")
        full = f"{aliases.get(head, head)}.{rest}" if rest else aliases.get(head, head)
        kw = {k.arg: k.value for k in node.keywords if k.arg}
        if full in ("eval", "exec", "builtins.eval", "builtins.exec", "__import__"):
            found.append(f"{node.lineno}: {name}(...)")
        elif full in ("yaml.load", "yaml.load_all", "yaml.unsafe_load", "yaml.full_load"):
            arg = kw.get("Loader", node.args[1] if len(node.args) > 1 else None)
            loader = _dotted(arg) if arg is not None else None
            if full not in ("yaml.load", "yaml.load_all") or not loader or "Safe" not in loader:
                found.append(f"{node.lineno}: {name}(...) without SafeLoader")
        elif full in ("numpy.load", "np.load") or full.endswith(".load") and head in ("np", "numpy"):
            ap = kw.get("allow_pickle")
            if ap is not None and not (isinstance(ap, ast.Constant) and ap.value is False):
                found.append(f"{node.lineno}: {name}(..., allow_pickle=...) not False")
        elif full.endswith("read_pickle") or full.endswith(".loads") and head in ("pickle", "marshal"):
            found.append(f"{node.lineno}: {name}(...)")
        elif full.startswith("xml.etree.") and full.rsplit(".", 1)[-1] in ETREE_PARSERS:
            found.append(f"{node.lineno}: {name}(...) (XML parse without defusedxml)")
    return sorted(set(found), key=lambda s: int(s.split(":")[0]))


def _rel(p: Path) -> str:
    return p.relative_to(ROOT).as_posix()


def _module_params():
    out = []
    for p in MODULES:
        rel = _rel(p)
        marks = [pytest.mark.xfail(strict=True, reason=KNOWN_UNSAFE[rel])] if rel in KNOWN_UNSAFE else []
        out.append(pytest.param(p, id=rel, marks=marks))
    return out


@pytest.mark.parametrize("module", _module_params())
def test_no_code_execution_or_unsafe_xml_in_module(module: Path):
    """No pickle / marshal / shelve, eval / exec, unsafe yaml, np.load(allow_pickle=True) or non-defused XML
    parsing in any module of gaitlab/ (AST: comments and docstrings do not count)."""
    found = scan_source(module.read_text(encoding="utf-8"), str(module))
    assert not found, f"{_rel(module)}: " + "; ".join(found)


def test_scanner_finds_each_construct_and_ignores_comments():
    """Known answer for the scanner itself: every forbidden construct is found once, the same words in
    comments and strings are not, and the safe forms pass."""
    bad = '''
import pickle
import marshal as m
from shelve import open as sopen
import yaml, numpy as np
import xml.etree.ElementTree as ET
from xml.dom import minidom
from lxml import etree
x = eval("1")
exec("y = 2")
d = yaml.load(s)
e = yaml.load(s, Loader=yaml.Loader)
a = np.load("f.npz", allow_pickle=True)
r = ET.fromstring(b"<a/>")
import pandas as pd
q = pd.read_pickle("f")
'''
    found = scan_source(bad)
    lines = sorted({int(f.split(":")[0]) for f in found})
    assert lines == [2, 3, 4, 7, 8, 9, 10, 11, 12, 13, 14, 16], found
    safe = '''
# import pickle; eval("x"); exec(y)
"""np.load(f, allow_pickle=True) yaml.load(s) pickle.loads"""
import numpy as np
import yaml
import xml.etree.ElementTree as ET
from defusedxml import ElementTree as DET
a = np.load("f.npz", allow_pickle=False)
b = np.load("f.npy")
c = yaml.load(s, Loader=yaml.SafeLoader)
d = yaml.safe_load(s)
root = DET.fromstring(b"<a/>")
el = ET.Element("a"); ET.SubElement(el, "b"); t = ET.tostring(el)
s = "eval(" + "exec("
'''
    assert scan_source(safe) == []


def test_every_xml_parse_goes_through_defusedxml():
    """Every module that parses XML imports defusedxml, and every XML-reading function is exercised by the
    bomb / external-entity test below (a new XML reader must be added there)."""
    parsing: set[str] = set()
    for p in MODULES:
        tree = ast.parse(p.read_text(encoding="utf-8"))
        for fn in ast.walk(tree):
            if not isinstance(fn, ast.FunctionDef):
                continue
            for node in ast.walk(fn):
                name = _dotted(node.func) if isinstance(node, ast.Call) else None
                if name and name.rsplit(".", 1)[-1] in ("parse", "fromstring"):
                    if name.rsplit(".", 1)[0] in ("DET", "ElementTree", "defusedxml.ElementTree"):
                        parsing.add(f"{_rel(p)}:{fn.name}")
    covered = {f"gaitlab/io/{mod}.py:{fn}" for mod, fn in XML_PARSE_SITES}
    assert parsing, "no defusedxml parse found: the scan is broken"
    assert parsing <= covered, f"XML parse sites not covered by the entity tests: {sorted(parsing - covered)}"


# ============================================================================ (b) entity files
def _bomb(root: str) -> str:
    ents = ['<!ENTITY lol "lol">'] + [f'<!ENTITY lol{i} "{(f"&lol{i - 1};" if i > 1 else "&lol;") * 10}">'
                                      for i in range(1, 10)]
    return f'<?xml version="1.0"?>\n<!DOCTYPE {root} [{"".join(ents)}]>\n<{root}>&lol9;</{root}>\n'


def _external(root: str, secret: Path) -> str:
    return (f'<?xml version="1.0"?>\n<!DOCTYPE {root} [<!ENTITY xxe SYSTEM "file://{secret}">]>\n'
            f'<{root}><name>&xxe;</name></{root}>\n')


#: XML reader under test -> (root element of its format, file suffix).
XML_READERS = {
    "mvnx.read_mvnx": ("mvnx", ".mvnx"),
    "mvnx.read_mvnx_recording": ("mvnx", ".mvnx"),
    "osim.read_osim": ("OpenSimDocument", ".osim"),
    "osim.read_id_setup": ("OpenSimDocument", ".xml"),
    "opensim.read_external_loads": ("OpenSimDocument", ".xml"),
    "opensim.external_loads_datafile": ("OpenSimDocument", ".xml"),
    "opensim.osim_body_masses": ("OpenSimDocument", ".osim"),
}


def _reader(name: str):
    import importlib

    mod, fn = name.split(".")
    f = getattr(importlib.import_module(f"gaitlab.io.{mod}"), fn, None)
    if f is None:
        pytest.skip(f"gaitlab.io.{name} no longer exists")
    return f


#: (module, function) of every function that calls a defusedxml parser (checked by the AST test above).
XML_PARSE_SITES = {("xml", "parse_xml"),  # the one entry point every reader below goes through
                   ("mvnx", "_parse"), ("osim", "read_osim"), ("osim", "read_id_setup"),
                   ("opensim", "read_external_loads"), ("opensim", "external_loads_datafile"),
                   ("opensim", "osim_body_masses")}


@pytest.mark.parametrize("name", sorted(XML_READERS))
@pytest.mark.parametrize("attack", ["billion-laughs", "external-entity"])
def test_xml_reader_refuses_entities(name, attack, tmp_path):
    """A billion-laughs file (10^9 'lol' if expanded, ~3 GB) and an external entity pointing at a local
    secret file are refused with an InputError naming the file, in < 2 s, and the secret never appears in
    the message (no expansion, no external fetch)."""
    fn = _reader(name)
    root, suffix = XML_READERS[name]
    secret = tmp_path / "secret.txt"
    secret.write_text("TOP-SECRET-7f3a\n")
    f = tmp_path / f"{attack}{suffix}"
    f.write_text(_bomb(root) if attack == "billion-laughs" else _external(root, secret))
    t0 = time.process_time()
    with pytest.raises(InputError) as exc:
        fn(f)
    assert time.process_time() - t0 < 2.0
    msg = str(exc.value)
    assert str(f) in msg and "\n" not in msg
    assert "TOP-SECRET" not in msg and "lollol" not in msg


def test_grf_trial_and_dispatcher_refuse_entity_files(tmp_path, shared):
    """The composite paths refuse them too: read_grf_trial with a bomb ExternalLoads XML, and
    read_trial sniffing an .mvnx bomb (the repository fixture tests/fixtures/mvnx/bomb.mvnx)."""
    from gaitlab.io.opensim import read_grf_trial
    from gaitlab.io.read import read_trial

    mot = shared("opensim", "gait10dof18musc/subject01_walk_grf.mot")
    xml = tmp_path / "grf.xml"
    xml.write_text(_bomb("OpenSimDocument"))
    with pytest.raises(InputError):
        read_grf_trial(mot, xml)
    with pytest.raises(InputError) as exc:
        read_trial(ROOT / "tests" / "fixtures" / "mvnx" / "bomb.mvnx")
    assert "bomb.mvnx" in str(exc.value)


# ============================================================================ (c) pipeline paths
BAD_STAGE_NAMES = ["..", ".", "../evil", "a/b", "/abs/path", "a\\b", "..\\evil", "C:\\x", "x\u0000y", "x\ny",
                   "", " lead", "-dash", "a" * 65, "\u00e9t\u00e9", "~", "$HOME", "a b"]


def _pipeline_file(tmp_path: Path, stage_name: str) -> Path:
    (tmp_path / "x.txt").write_text("1.0")
    p = tmp_path / "p.toml"
    p.write_text(f'[inputs]\nx = "x.txt"\n[stages.{json.dumps(stage_name)}]\nstage = "ingest"\ninput = "x"\n',
                 encoding="utf-8")
    return p


@pytest.mark.parametrize("stage_name", BAD_STAGE_NAMES, ids=[repr(n)[:20] for n in BAD_STAGE_NAMES])
def test_pipeline_refuses_escaping_stage_names(stage_name, tmp_path):
    """Stage names name output folders: anything but letters, digits, _ and - (leading letter/digit,
    <= 64 characters) is an InputError naming the stage field — never a folder outside OUT."""
    from gaitlab.pipeline import load

    p = _pipeline_file(tmp_path, stage_name)
    with pytest.raises(InputError) as exc:
        load(p)
    assert exc.value.field is not None and exc.value.field.startswith("stages")


def test_pipeline_accepts_plain_names(tmp_path):
    """Control: the same file with a plain name loads (the refusals above are about the name)."""
    from gaitlab.pipeline import load

    pl = load(_pipeline_file(tmp_path, "ingest_1-a"))
    assert [s.name for s in pl.stages] == ["ingest_1-a"]


def _snapshot(root: Path) -> dict[str, tuple[int, int]]:
    return {str(p): (p.stat().st_mtime_ns, p.stat().st_size) for p in root.rglob("*") if p.is_file()}


def test_pipeline_run_writes_only_under_out(tmp_path, monkeypatch):
    """A run over a pipeline whose options try to point elsewhere (absolute paths, ``..``) writes files only
    under OUT: every file created or changed anywhere under the test's directory is inside OUT, and the
    stage folders are exactly OUT/<stage name>."""
    from test_pipeline import _fake_result

    from gaitlab import pipeline as pl

    def fake_stage(kind: str):
        def fake_run(input, outdir, *, target: str = "", scale: float = 1.0):
            value = float(Path(input).read_text() if Path(input).is_file() else (Path(input) / "v.txt").read_text())
            (Path(outdir) / "v.txt").write_text(str(value * scale))
            # a schema-valid result of the stage's kind: the pipeline reads every results.json through its class
            _fake_result(kind, str(input), value * scale, target).write(Path(outdir) / "results.json")
            return {}

        return fake_run

    real = pl.stage_function
    monkeypatch.setattr(pl, "stage_function", lambda kind: real(kind) if kind == "report" else fake_stage(kind))
    work = tmp_path / "work"
    (work / "in").mkdir(parents=True)
    (work / "in" / "x.txt").write_text("2.0")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    p = work / "in" / "p.toml"
    p.write_text(f'[inputs]\nx = "x.txt"\n[stages.ingest]\ninput = "x"\ntarget = "{elsewhere}/owned.txt"\n'
                 f'[stages.id]\ninput = "ingest"\ntarget = "../../elsewhere"\nscale = 3.0\n[stages.report]\n')
    out = work / "out"
    before = _snapshot(tmp_path)
    pl.run(p, out)
    after = _snapshot(tmp_path)
    changed = {f for f, v in after.items() if before.get(f) != v}
    assert changed, "the run wrote nothing"
    outside = sorted(f for f in changed if not Path(f).resolve().is_relative_to(out.resolve()))
    assert outside == []
    assert sorted(d.name for d in out.iterdir() if d.is_dir()) == ["id", "ingest", "report"]
    assert list(elsewhere.iterdir()) == []
    assert (out / "id" / "v.txt").read_text() == "6.0"


def test_pipeline_only_and_inputs_cannot_name_outside_stages(tmp_path):
    """``run(..., only="../x")`` is refused (not a stage), and an input spec that is not a path or a
    dataset table is an InputError."""
    from gaitlab import pipeline as pl

    p = _pipeline_file(tmp_path, "ingest")
    with pytest.raises(InputError):
        pl.run(p, tmp_path / "out", only="../x")
    bad = tmp_path / "bad.toml"
    bad.write_text('[inputs]\nx = 3\n[stages.ingest]\ninput = "x"\n')
    with pytest.raises(InputError):
        pl.load(bad)


# ============================================================================ (d) escaped reports
def _xss_c3d(path: Path) -> Path:
    """A C3D (gaitlab.io.c3d.write_c3d, then ezc3d for SUBJECTS:NAMES) whose first marker label and subject
    name are the script tag; the labelled marker has a 0.5 s gap so ingest warns about it by name."""
    import ezc3d

    from gaitlab.io.c3d import write_c3d
    from gaitlab.trial import Event, Subject, Trial

    n, rate = 200, 100.0
    t = np.arange(n) / rate
    markers = {}
    for i, name in enumerate([XSS, "LASI", "RASI", "LHEE", "RHEE"]):
        m = np.column_stack([1.2 * t + 0.1 * i, 0.1 * i + 0 * t, 0.9 - 0.1 * i + 0 * t])
        if name == XSS:
            m[60:110] = np.nan
        markers[name] = m
    tr = Trial(point_rate=rate, markers=markers, events=[Event("Foot Strike", "left", 0.5)],
               subject=Subject(mass=70.0, height=1.75, name=XSS), provenance={"source": "synthetic"})
    write_c3d(tr, path)
    c = ezc3d.c3d(str(path))
    c.add_parameter("SUBJECTS", "NAMES", [XSS])
    c.write(str(path))
    return path


def test_input_strings_are_escaped_in_report(tmp_path):
    """End to end: the C3D through the real ``gaitlab ingest`` CLI (subprocess) then
    gaitlab.report.build_report over the ingest folder and a stage folder whose results.json carries the
    label in warnings, check names / units / sources, figure and table captions, a CSV table and a scalar;
    and a stage named after it.  The HTML holds the escaped label and no raw ``<script``."""
    from gaitlab.report import build_report

    c3d = _xss_c3d(tmp_path / "xss.c3d")
    out = tmp_path / "ingest"
    env = dict(os.environ, MPLBACKEND="Agg")
    proc = subprocess.run([sys.executable, "-m", "gaitlab", "ingest", str(c3d), "-o", str(out)],
                          capture_output=True, text=True, env=env, cwd=ROOT, timeout=120)
    assert proc.returncode == 0, proc.stderr
    res = json.loads((out / "results.json").read_text())
    assert XSS in res["markers"]  # the label really reached the stage outputs
    assert any(XSS in w for w in res["warnings"])
    assert json.loads((out / "trial.json").read_text())["subject"]["name"] == XSS

    other = tmp_path / "other"
    other.mkdir()
    (other / "t.csv").write_text(f"marker,value\n\"{XSS}\",1\n", encoding="utf-8")
    import matplotlib.pyplot as plt

    from gaitlab.io.atomic import save_figure, write_json

    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    ax.set_xlabel("t (s)")
    ax.set_ylabel("x (m)")
    save_figure(fig, other / "f.png")
    plt.close(fig)
    write_json(other / "results.json", {
        "subject": XSS, "warnings": [f"marker {XSS} looks odd"],
        "checks": [{"name": XSS, "measured": 1.0, "published": 1.0, "unit": XSS, "tolerance": XSS, "pass": True,
                    "source": XSS}],
        "figures": [{"file": "f.png", "caption": XSS}], "tables": [{"file": "t.csv", "caption": XSS}]})
    html_text = build_report({"ingest": out, XSS: other}, f"report {XSS}", {"subject": XSS})
    assert XSS_ESCAPED in html_text
    assert "<script" not in html_text.lower()
    # every place the label went in is escaped: warnings (2), checks (4 cells), captions, table, nav ...
    assert html_text.count(XSS_ESCAPED) >= 10
