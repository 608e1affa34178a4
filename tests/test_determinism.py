"""Determinism (issue 9 §4): two runs of the same pipeline give byte-identical outputs.

The two runs differ in everything that must not matter: output folder, working directory,
``PYTHONHASHSEED`` (set / dict-of-str iteration order) and the BLAS thread count.  Every
output file except ``provenance.json`` (run times, timestamps) must be byte-identical:
results.json, CSVs, PNGs, npz tables, the HTML report.
"""

from __future__ import annotations

import ast
import json
import re
from pathlib import Path

from pipeline_runs import two_runs

ROOT = Path(__file__).resolve().parent.parent
PIPELINES = ROOT / "pipelines"
#: ISO-8601 date-times (what a timestamp inside results would look like).
TIMESTAMP = re.compile(r"\b20\d\d-[01]\d-[0-3]\dT[0-2]\d:[0-5]\d")


def files(out: Path) -> dict[str, Path]:
    return {str(p.relative_to(out)): p for p in sorted(out.rglob("*")) if p.is_file()}


def png_chunks(path: Path) -> list[str]:
    """Chunk types of a PNG file."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", path
    i, out = 8, []
    while i < len(data):
        n = int.from_bytes(data[i:i + 4], "big")
        out.append(data[i + 4:i + 8].decode("ascii"))
        i += 12 + n
    return out


#: A numpy scalar's repr inside a note or warning (``np.float64(11.04...)``): a value formatted without a format.
NUMPY_REPR = re.compile(r"np\.(?:float|int|uint|bool)\w*\(")


def assert_identical(a: Path, b: Path) -> dict[str, int]:
    fa, fb = files(a), files(b)
    assert sorted(fa) == sorted(fb)
    differ = [rel for rel in fa if rel != "provenance.json" and fa[rel].read_bytes() != fb[rel].read_bytes()]
    assert differ == [], f"differ between the two runs: {differ}"
    counts: dict[str, int] = {}
    for rel, p in fa.items():
        counts[p.suffix or p.name] = counts.get(p.suffix or p.name, 0) + 1
        if p.suffix == ".png":  # saved by save_figure: no tEXt / iTXt / tIME chunks (software, dates)
            assert not {"tEXt", "iTXt", "zTXt", "tIME"} & set(png_chunks(p)), rel
        if p.name == "results.json":
            text = p.read_text()
            assert not TIMESTAMP.search(text), f"{rel} holds a timestamp"
            assert str(a) not in text and str(a.parent) not in text, f"{rel} holds the output folder's path"
            leaked = NUMPY_REPR.findall(text)
            assert not leaked, f"{rel} holds numpy reprs in text meant for people: {leaked[:3]}"
    return counts


def test_demo_pipeline_byte_identical(tmp_path):
    """``pipelines/demo.toml`` twice: every file except provenance.json byte-identical.

    Tolerance: none (byte equality).  Covers the seeded echo training (BLAS pinned to one
    thread by the stage; here the environment asks for 1 vs 2 threads), sorted JSON keys and
    10 significant digits, CSV float format, PNGs without metadata, and paths under OUT
    recorded relative to it (the two output folders differ).
    """
    a, b = two_runs(PIPELINES / "demo.toml", tmp_path)
    counts = assert_identical(a, b)
    print(f"demo: identical files by kind {counts}")
    assert counts.get(".png", 0) >= 10 and counts.get(".csv", 0) >= 10
    combined = json.loads((a / "results.json").read_text())
    assert set(combined["stages"]) >= {"ingest", "id", "phases", "stiffness", "echo", "prosthesis", "report"}


def test_reference_pipeline_byte_identical(reference_runs):
    """``pipelines/reference.toml`` (real public data) twice: byte-identical except provenance.json.

    Skipped when the reference datasets are not available (GAITLAB_DATA unset).  The two runs are the
    session's ``reference_runs`` (conftest), which test_results_schema validates too.
    """
    a, b = reference_runs
    counts = assert_identical(a, b)
    print(f"reference: identical files by kind {counts}")
    assert counts.get(".png", 0) >= 5


# ------------------------------------------------------------------ static: every output is atomic
WRITERS = {"savefig", "to_csv", "savez", "savez_compressed", "write_text", "write_bytes", "to_json_file"}


def _atomic_targets(tree: ast.AST) -> set[str]:
    """Names bound by ``with atomic_open(...) as NAME``, ``NAME = io.BytesIO()`` or ``fd, NAME = tempfile.mkstemp(...)``
    (a private temporary renamed into place) anywhere in the module."""
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.With):
            for item in node.items:
                c = item.context_expr
                fn = c.func.attr if isinstance(c, ast.Call) and isinstance(c.func, ast.Attribute) else \
                    c.func.id if isinstance(c, ast.Call) and isinstance(c.func, ast.Name) else None
                if fn == "atomic_open" and isinstance(item.optional_vars, ast.Name):
                    names.add(item.optional_vars.id)
        if isinstance(node, ast.Assign) and isinstance(node.value, ast.Call):
            f = node.value.func
            if (isinstance(f, ast.Attribute) and f.attr == "BytesIO") or (isinstance(f, ast.Name)
                                                                           and f.id == "BytesIO"):
                names.update(t.id for t in node.targets if isinstance(t, ast.Name))
            if isinstance(f, ast.Attribute) and f.attr == "mkstemp":
                for t in node.targets:
                    if isinstance(t, ast.Tuple) and isinstance(t.elts[-1], ast.Name):
                        names.add(t.elts[-1].id)
    return names


def test_every_output_goes_through_atomic_writers():
    """No module outside gaitlab/io/atomic.py writes a file directly.

    Every ``savefig`` / ``to_csv`` / ``np.savez`` / ``write_text`` / ``write_bytes`` / ``open(.., 'w')``
    in gaitlab/ must target a handle from ``atomic_open`` (or an in-memory buffer), so a killed
    run never leaves a partial file under a final name and PNGs carry no metadata.
    """
    bad = []
    for path in sorted((ROOT / "gaitlab").rglob("*.py")):
        if path.name == "atomic.py":
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        ok_names = _atomic_targets(tree)
        for node in ast.walk(tree):
            if not isinstance(node, ast.Call):
                continue
            f = node.func
            if isinstance(f, ast.Attribute) and f.attr in WRITERS:
                first = node.args[0] if node.args else None
                if not (isinstance(first, ast.Name) and first.id in ok_names):
                    bad.append(f"{path.relative_to(ROOT)}:{node.lineno} .{f.attr}()")
            if isinstance(f, ast.Name) and f.id == "open" and len(node.args) >= 2:
                mode, target = node.args[1], node.args[0]
                if isinstance(target, ast.Name) and target.id in ok_names:
                    continue
                if isinstance(mode, ast.Constant) and isinstance(mode.value, str) and set(mode.value) & set("wax+"):
                    bad.append(f"{path.relative_to(ROOT)}:{node.lineno} open(.., {mode.value!r})")
    assert bad == [], f"direct (non-atomic) writes: {bad}"


def test_paths_relative_to_output_root(tmp_path):
    """Known answers: inside ``paths_relative_to(root)`` every string (value or key) holding
    ``root/`` loses that prefix; paths elsewhere, and everything outside the context, are untouched."""
    from gaitlab.io.atomic import paths_relative_to, to_json

    root = tmp_path / "run"
    obj = {"input": str(root / "ingest"), "p": root / "id" / "joints.csv", "other": "/data/walk.c3d",
           "msg": f"read {root / 'ingest' / 'markers.npz'}: ok", str(root / "k"): 1, "near": str(root) + "x/y"}
    with paths_relative_to(root):
        got = json.loads(to_json(obj))
    assert got == {"input": "ingest", "p": "id/joints.csv", "other": "/data/walk.c3d",
                   "msg": "read ingest/markers.npz: ok", "k": 1, "near": str(root) + "x/y"}
    assert json.loads(to_json(obj))["input"] == str(root / "ingest")
