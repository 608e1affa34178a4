"""OUT/results.json against docs/results.schema.json (issue 8 §2).

The schema is JSON Schema draft 2020-12 restricted to the keywords a small validator in this
file implements — ``type``, ``required``, ``properties``, ``additionalProperties``, ``items``,
``enum``, ``anyOf`` and local ``$ref`` — so no new dependency is needed; the schema walk below
fails on any other keyword, so nothing in the schema is silently ignored.

* the validator itself on small schemas with known answers (and a missing key, a wrong
  type, a bad enum value, a failing ``anyOf`` are each caught);
* the demo pipeline (embedded synthetic walk, every stage) run into a temporary folder:
  the whole results.json validates, and each stage against the ``$defs`` entry of its kind
  (the kind read from the stage's ``.gaitlab-stage.json`` manifest);
* negative cases on the real demo results: dropping a required key (a check's ``pass``, the
  echo RMSE, an AVSPA mode metric) or the stage kind's own key is reported with its path;
* the demo report's summary agrees with results.json (pass count, one "outside tolerance"
  row per failed check);
* the reference pipeline on the real datasets when GAITLAB_DATA is set (else skipped).
"""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import pytest

from gaitlab.results import ANNOTATION_KEYWORDS, CHECKED_KEYWORDS, validate
from gaitlab.results import resolve_ref as _resolve

ROOT = Path(__file__).resolve().parent.parent
SCHEMA_PATH = ROOT / "docs" / "results.schema.json"

#: Keywords the validator (gaitlab.results.validate) checks, and the annotation keywords it may skip.
CHECKED = CHECKED_KEYWORDS
ANNOTATIONS = ANNOTATION_KEYWORDS


def _walk_keywords(schema: Any, where: str = "$") -> list[str]:
    """Keywords in a schema that the validator would not check (should be none)."""
    bad = []
    if isinstance(schema, dict):
        for k, v in schema.items():
            if k not in CHECKED | ANNOTATIONS:
                bad.append(f"{where}.{k}")
            if k in ("properties", "$defs"):
                for name, sub in v.items():
                    bad += _walk_keywords(sub, f"{where}.{k}.{name}")
            elif k in ("items", "additionalProperties") and isinstance(v, dict):
                bad += _walk_keywords(v, f"{where}.{k}")
            elif k == "anyOf":
                for i, sub in enumerate(v):
                    bad += _walk_keywords(sub, f"{where}.anyOf[{i}]")
    return bad


@pytest.fixture(scope="module")
def schema() -> dict[str, Any]:
    return json.loads(SCHEMA_PATH.read_text(encoding="utf-8"))


def _run(pipeline: Path, out: Path) -> dict[str, Any]:
    from gaitlab import pipeline as pl

    pl.run(pipeline, out)
    return json.loads((out / "results.json").read_text(encoding="utf-8"))


def _kinds(out: Path, results: dict[str, Any]) -> dict[str, str]:
    """Stage name -> stage kind, from each stage folder's cache manifest."""
    return {name: json.loads((out / name / ".gaitlab-stage.json").read_text())["stage"] for name in results["stages"]}


@pytest.fixture(scope="module")
def demo(tmp_path_factory) -> tuple[Path, dict[str, Any]]:
    out = tmp_path_factory.mktemp("demo")
    return out, _run(ROOT / "pipelines" / "demo.toml", out)


# ----------------------------------------------------------------------------------- validator
def test_schema_uses_only_checked_keywords(schema):
    """Draft 2020-12, every $ref resolves, and no keyword the validator would skip."""
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    assert _walk_keywords(schema) == []
    refs: list[str] = []

    def collect(node: Any) -> None:
        if isinstance(node, dict):
            if "$ref" in node:
                refs.append(node["$ref"])
            for v in node.values():
                collect(v)
        elif isinstance(node, list):
            for v in node:
                collect(v)

    collect(schema)
    assert refs
    for r in refs:
        assert isinstance(_resolve(r, schema), dict), r


def test_schema_covers_every_stage_kind(schema):
    from gaitlab.pipeline import STAGE_ORDER

    assert set(STAGE_ORDER) <= set(schema["$defs"])
    branches = {b["$ref"].rsplit("/", 1)[1] for b in schema["properties"]["stages"]["additionalProperties"]["anyOf"]}
    assert branches == set(STAGE_ORDER)


def test_validator_known_answers():
    s = {"type": "object", "required": ["a", "b"],
         "properties": {"a": {"type": "integer"}, "b": {"type": "array", "items": {"enum": ["x", "y"]}},
                        "c": {"type": ["number", "null"]}, "d": {"$ref": "#/$defs/pos"}},
         "additionalProperties": False, "$defs": {"pos": {"anyOf": [{"type": "string"}, {"type": "boolean"}]}}}
    assert validate({"a": 1, "b": ["x", "y"], "c": None, "d": "s"}, s) == []
    assert validate({"a": 1, "b": [], "c": 2.5, "d": True}, s) == []
    assert validate({"b": []}, s) == ["$: missing required key 'a'"]
    assert validate({"a": 1.5, "b": []}, s) == ["$.a: expected integer, got float 1.5"]
    assert validate({"a": True, "b": []}, s)[0].startswith("$.a: expected integer")  # bool is not an integer
    assert validate({"a": 1, "b": ["z"]}, s) == ["$.b[0]: 'z' not one of ['x', 'y']"]
    assert validate({"a": 1, "b": [], "e": 0}, s) == ["$: unexpected key 'e'"]
    assert validate({"a": 1, "b": [], "d": 3}, s)[0].startswith("$.d: matches none of 2 anyOf branches")
    assert validate([], s) == ["$: expected object, got list []"]
    # an object schema under additionalProperties applies to every other key
    m = {"type": "object", "additionalProperties": {"type": "number"}}
    assert validate({"x": 1, "y": 2.0}, m) == []
    assert validate({"x": 1, "y": "2"}, m) == ["$.y: expected number, got str '2'"]


# ----------------------------------------------------------------------------------- demo run
def test_demo_results_validate(schema, demo):
    """The whole demo results.json validates, and each stage against its own kind's definition."""
    out, res = demo
    assert validate(res, schema) == []
    kinds = _kinds(out, res)
    assert {"ingest", "id", "phases", "stiffness", "echo", "prosthesis", "stability", "report"} <= set(kinds.values())
    for name, kind in kinds.items():
        errs = validate(res["stages"][name], schema["$defs"][kind], schema, f"$.stages.{name}")
        assert errs == [], errs
    # the per-stage folder's results.json is the same document
    for name in res["stages"]:
        assert json.loads((out / name / "results.json").read_text()) == res["stages"][name]


@pytest.mark.parametrize("where, key", [
    (("stages", "echo"), "rmse_deg"),
    (("stages", "stiffness", "left", "midstance"), "mean"),
    (("stages", "prosthesis", "avspa", "modes", "passive"), "swing_delay_s"),
    (("stages", "prosthesis", "sea", "drivetrain"), "meets_demand"),
    (("stages", "mos", "mos", "left"), "l_m"),
    (("stages", "ingest"), "sha256"),
    ((), "gaitlab_version"),
])
def test_missing_key_is_caught(schema, demo, where, key):
    """Dropping one required key from the real demo results is reported, naming the key."""
    out, res = demo
    bad = copy.deepcopy(res)
    node = bad
    for w in where:
        node = node[w]
    del node[key]
    kinds = _kinds(out, res)
    if len(where) >= 2:  # validate the stage against its own kind: the error names the full path
        name = where[1]
        errs = validate(bad["stages"][name], schema["$defs"][kinds[name]], schema, f"$.stages.{name}")
        assert f"$.{'.'.join(where)}: missing required key {key!r}" in errs, errs
    assert validate(bad, schema) != []  # and the whole document no longer validates


def test_bad_check_entry_is_caught(schema, demo):
    """A check without ``pass`` or with a string ``measured`` fails, in any stage."""
    out, res = demo
    bad = copy.deepcopy(res)
    c = bad["stages"]["prosthesis"]["checks"][0]
    del c["pass"]
    c["measured"] = "1.0"
    errs = validate(bad["stages"]["prosthesis"], schema["$defs"]["prosthesis"], schema, "$.stages.prosthesis")
    assert "$.stages.prosthesis.checks[0]: missing required key 'pass'" in errs
    assert any(e.startswith("$.stages.prosthesis.checks[0].measured: expected number or null") for e in errs)


def _without_side(name: str) -> str:
    """A check's name without its side word ("left k_CP per kg", "k_CP per kg (right)", "l_ankle ...")."""
    import re

    m = re.match(r"^(?:left|right)\s+(.*)$", name) or re.match(r"^(.*?)\s*\((?:left|right)\)$", name)
    if m:
        return m.group(1)
    return re.sub(r"\b[lr]_(?=[a-z])", "", name, count=1)


def test_report_summary_matches_results(demo):
    """The demo report's summary is computed from results.json: its pass count equals the
    checks with ``pass: true`` over those with a verdict, and its "outside tolerance" table has
    one row per ``pass: false`` check, each naming the stage and the quantity."""
    import html as html_mod
    import re

    out, res = demo
    text = (out / "report" / "report.html").read_text(encoding="utf-8")
    checks = [(name, c) for name, st in res["stages"].items() for c in st.get("checks", [])]
    n_pass = sum(c["pass"] is True for _, c in checks)
    n_fail = sum(c["pass"] is False for _, c in checks)
    assert n_pass and n_fail  # the demo has both (see the report): the test can fail either way
    assert f"{n_pass} / {n_pass + n_fail}</b>published values within tolerance" in text
    summary = text[text.index("<section id=summary>"):text.index("</section>", text.index("<section id=summary>"))]
    assert f"Outside tolerance ({n_fail})" in summary
    rows = re.findall(r"<tr class=failrow>(.*?)</tr>", summary)
    cells = [[html_mod.unescape(re.sub(r"<[^>]+>", "", c)) for c in re.findall(r"<td[^>]*>(.*?)</td>", r)]
             for r in rows]
    # the summary shows a quantity's left and right checks as one row, "NAME (left / right)" or "NAME (side)"
    # (issue 16 §4): one row per (stage, quantity without its side word) among the failed checks
    expected = sorted({(s, _without_side(c["name"])) for s, c in checks if c["pass"] is False})
    assert sorted((c[0], re.sub(r" \((?:left / right|left|right)\)$", "", c[1])) for c in cells) == expected
    # each stage's section shows all its checks, one result cell each
    sections = text.replace(summary, "")
    assert sections.count("<td class=pass>pass</td>") == n_pass
    assert sections.count("<td class=fail>FAIL</td>") == n_fail  # each stage's own row (the summary merges sides)


# ----------------------------------------------------------------------------------- reference run
def test_reference_results_validate(schema, reference_runs):
    """pipelines/reference.toml on the real datasets (needs GAITLAB_DATA; the session's ``reference_runs``, which
    test_determinism compares): every stage validates against its kind's definition."""
    out = reference_runs[0]
    res = json.loads((out / "results.json").read_text(encoding="utf-8"))
    assert validate(res, schema) == []
    for name, kind in _kinds(out, res).items():
        errs = validate(res["stages"][name], schema["$defs"][kind], schema, f"$.stages.{name}")
        assert errs == [], errs
