"""Unit tests of the corpus layer (gaitlab.corpus): index, registry block, reasons, check tabulation,
time limit, crash vs error, table and page; plus the registered corpus against its files."""

from __future__ import annotations

import csv
import time
from pathlib import Path

import numpy as np
import pytest

from gaitlab import corpus, datasets
from gaitlab.errors import InputError

HEADER = "\t".join(corpus.INDEX_COLUMNS)


def _index(tmp_path: Path, rows: list[dict[str, str]]) -> Path:
    p = tmp_path / "CORPUS.tsv"
    with open(p, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(corpus.INDEX_COLUMNS), delimiter="\t")
        w.writeheader()
        w.writerows(rows)
    return p


def _row(**kw: str) -> dict[str, str]:
    r = {c: "" for c in corpus.INDEX_COLUMNS}
    r.update(file="lab__a b.c3d", repo="o/r", commit="c" * 40, path="dir with space/a b.c3d", licence="MIT",
             bytes="10", sha256="0" * 64)
    r.update(kw)
    return r


def test_read_index_and_registry_block(tmp_path):
    """The registry block names each file with its sha256, size, licence and the GitHub raw address at the
    recorded commit (spaces percent-encoded); the index itself is marked derived (no public address)."""
    import tomllib

    rows = corpus.read_index(_index(tmp_path, [_row()]))
    block = corpus.registry_toml(rows, "1" * 64, 99)
    ds = tomllib.loads(block)["datasets"]["corpus"]
    f0, f1 = ds["files"]
    assert f0 == {"path": "lab__a b.c3d", "sha256": "0" * 64, "size": 10, "license": "MIT",
                  "url": "https://raw.githubusercontent.com/o/r/" + "c" * 40 + "/dir%20with%20space/a%20b.c3d"}
    assert f1["path"] == "CORPUS.tsv" and f1["derived"] is True and f1["url"] == "" and f1["size"] == 99


def test_read_index_refuses_missing_columns(tmp_path):
    p = tmp_path / "CORPUS.tsv"
    p.write_text("file\trepo\nx.c3d\to/r\n")
    with pytest.raises(InputError, match="columns .*missing"):
        corpus.read_index(p)
    p2 = _index(tmp_path, [_row(file="")])
    with pytest.raises(InputError, match="line 2 names no file"):
        corpus.read_index(p2)


def test_registered_corpus_matches_its_index(shared):
    """registry.toml's corpus block is what registry_toml makes of the local CORPUS.tsv, and every file's
    sha256 matches (datasets.verify)."""
    import tomllib

    index = shared("corpus", "CORPUS.tsv")
    rows = corpus.read_index(index)
    assert len(rows) == 51
    block = tomllib.loads(corpus.registry_toml(rows, datasets.sha256_file(index), index.stat().st_size))
    want = block["datasets"]["corpus"]["files"]
    got = datasets.get("corpus").files
    assert [(f.path, f.sha256, f.size, f.url, f.license) for f in got] == \
        [(f["path"], f["sha256"], f["size"], f["url"], f["license"]) for f in want]
    assert dict(datasets.verify("corpus")) == {f.path: "ok" for f in got}
    assert len(corpus.trial_files()) == 51


def test_trial_files_missing_and_unknown(monkeypatch, tmp_path):
    from gaitlab.errors import DatasetMissing

    monkeypatch.setenv("GAITLAB_DATA", str(tmp_path))
    with pytest.raises(DatasetMissing, match="corpus"):
        corpus.trial_files(["ktk__BTS.c3d"])
    with pytest.raises(InputError, match="not corpus files"):
        corpus.trial_files(["nope.c3d"])
    assert corpus.index_facts() == {}


@pytest.mark.parametrize("message, reason", [
    ("x.c3d: mass: no body mass in the recording; pass --mass KG", "no body mass"),
    ("x.c3d: no supported marker set (Plug-in Gait, ISB) is complete for either leg; missing LKNE", "marker set"),
    ("x.c3d: no force plate is ever loaded", "no plates"),
    ("x.c3d: events: no HS / TO events; expected the id stage's events.csv", "no events"),
    ("x.c3d: model_outputs: no ankle angles in the recording; run `gaitlab id`", "no angles / moments"),
    ("time limit of 120 s reached", "time limit"),
    ("something else entirely", "other"),
])
def test_reason_of(message, reason):
    assert corpus.reason_of(message) == reason


@pytest.mark.parametrize("name, kind", [
    ("Plug-in Gait left ankle moment r (stance)", "pig_moment"),
    ("left knee joint centre distance to LKJC (median)", "joint_centre"),
    ("events zeni vs forceplates: HS median |error|", "marker_events"),
    ("id on the ingest directory equals id on the recording", "ingest_id"),
    ("joint centre distance left knee (sagittal, median, model vs the lab's)", "joint_centre"),
    ("static cross-check left ankle: ID moment vs the plate wrench about the measured centre", "static_crosscheck"),
    ("Plug-in Gait right knee moment RMS (PiG stance, PiG low-passed at gaitlab's cutoff)", "pig_moment"),
    ("right k_CP per kg", None),
])
def test_check_kind(name, kind):
    assert corpus.check_kind(name) == kind


def _outcome(stage: str, checks: list[dict]) -> corpus.StageOutcome:
    return corpus.StageOutcome(stage, "ok", 0.1, results={"checks": checks})


def test_tabulate_checks_joint_sides_and_duplicates():
    """A joint-side is within the bars when all its checks with a verdict pass; checks without tolerance are
    information; a check repeated by a later stage (stiffness repeats phases' event checks) counts once."""
    ev = {"name": "events zeni vs file: HS median |error|", "tolerance": "<= 15", "pass": False}
    outs = [
        _outcome("id", [
            {"name": "Plug-in Gait left ankle moment r (stance)", "tolerance": ">= 0.97", "pass": True},
            {"name": "Plug-in Gait left ankle moment RMS (stance)", "tolerance": 0.1, "pass": True},
            {"name": "Plug-in Gait right ankle moment r (stance)", "tolerance": ">= 0.97", "pass": True},
            {"name": "Plug-in Gait right ankle moment RMS (stance)", "tolerance": 0.1, "pass": False},
            {"name": "Plug-in Gait left hip moment r (stance)", "tolerance": None, "pass": None},
        ]),
        _outcome("phases", [ev]),
        _outcome("stiffness", [ev, {"name": "right k_CP per kg", "tolerance": "x2", "pass": True}]),
    ]
    row = corpus.tabulate_checks(outs)
    assert (row["pig_moment_n"], row["pig_moment_pass"], row["pig_moment_info"]) == (4, 3, 1)
    assert (row["pig_sides"], row["pig_sides_within"], row["pig_sides_info"]) == (2, 1, 1)
    assert (row["marker_events_n"], row["marker_events_pass"]) == (1, 0)
    assert (row["other_n"], row["other_pass"]) == (1, 1)
    assert row["failed_checks"] == ["id: Plug-in Gait right ankle moment RMS (stance)",
                                    "phases: events zeni vs file: HS median |error|"]


def test_call_stage_error_crash_and_time_limit():
    """A gaitlab error is 'error' with its one line and reason; any other exception a 'crash' naming its type
    and place; a stage running past the budget stops with reason 'time limit'."""
    def bad_input() -> dict:
        raise InputError("/x/t.c3d", "no body mass in the recording;\n pass --mass KG", field="mass")

    def crash() -> dict:
        return {}["missing"]

    def slow() -> dict:
        t = time.perf_counter()
        while time.perf_counter() - t < 5:
            pass
        return {}

    o = corpus.call_stage("id", bad_input, lambda: 10.0)
    assert (o.status, o.reason) == ("error", "no body mass")
    assert o.error == "/x/t.c3d: mass: no body mass in the recording; pass --mass KG"
    o = corpus.call_stage("id", crash, lambda: 10.0)
    assert o.status == "crash" and o.error.startswith("KeyError") and "test_corpus_layer" not in o.error
    t0 = time.perf_counter()
    o = corpus.call_stage("id", slow, lambda: 0.3)
    assert (o.status, o.reason) == ("error", "time limit") and time.perf_counter() - t0 < 2.0
    o = corpus.call_stage("id", slow, lambda: 0.0)
    assert (o.status, o.reason) == ("error", "time limit")


def test_file_mass():
    assert corpus.file_mass({"subject": {"mass": 63.6}}) == 63.6
    assert corpus.file_mass({"subject": {"mass": None}}) is None
    assert corpus.file_mass({"subject": {"mass": 0.0}}) is None
    assert corpus.file_mass({}) is None


def test_table_and_page_one_row_per_trial(tmp_path):
    rows = []
    for name, status in (("a__1.c3d", "ok"), ("b__2.c3d", "error")):
        o = corpus.StageOutcome("id", status, 0.5, "" if status == "ok" else "no <markers> & more", "marker set")
        rows.append({"trial": name, "lab": corpus.lab_of(name), "ran": "id" if status == "ok" else "",
                     "errors": o.error, "reasons": "", "seconds": 0.5, "mass_source": "file",
                     "outcomes": [o.to_dict()], "failed_checks": []})
    cols = corpus.write_table(rows, tmp_path / "table.csv")
    assert cols[:3] == ["trial", "lab", "ran"] and "outcomes" not in cols
    with open(tmp_path / "table.csv", newline="") as fh:
        assert [r["trial"] for r in csv.DictReader(fh)] == ["a__1.c3d", "b__2.c3d"]
    tot = corpus.totals(rows)
    assert tot["id"] == {"ran": 1, "of": 2, "errors_by_reason": {"marker set": 1}}
    corpus.write_html(rows, tot, tmp_path / "index.html")
    page = (tmp_path / "index.html").read_text()
    assert page.count("<tr>") == 3 and "no &lt;markers&gt; &amp; more" in page
    assert corpus.lab_of("a__1.c3d") == "a / system not named"


def test_full_stances_from_phases_table(tmp_path):
    """A foot has a full stance when one stride row holds HS, FF, MDF and TO (SW may be missing)."""
    (tmp_path / "phases.csv").write_text(
        "side,stride,HS,FF,MDF,TO,HS_next,status\n"
        "left,0,1.4,,,,,dropped\n"
        "right,0,0.9,1.0,1.35,1.54,,ok\n"
        "right,1,1.9,2.0,2.3,2.5,2.9,ok\n")
    assert corpus.full_stances(tmp_path) == {"full_stance_feet": 1, "feet": 2, "full_stance_sides": ["right"]}
    (tmp_path / "phases.csv").write_text("side,stride,HS,TO\nleft,0,1,2\n")
    assert corpus.full_stances(tmp_path) is None
    assert corpus.full_stances(tmp_path / "none") is None


def test_marker_event_errors_summary():
    outs = [_outcome("phases", [
        {"name": "events zeni vs forceplates: HS median |error|", "measured": 60.51, "unit": "ms",
         "tolerance": "<= 15", "pass": False},
        {"name": "events zeni vs forceplates: TO median |error|", "measured": 13.8, "unit": "ms",
         "tolerance": "<= 15", "pass": True},
        {"name": "events oconnor vs forceplates: HS median |error|", "measured": 15.06, "unit": "ms",
         "tolerance": "<= 15", "pass": False}])]
    assert corpus.marker_event_errors(outs) == ("zeni vs forceplates: HS 60.5 ms, TO 13.8 ms; "
                                                "oconnor vs forceplates: HS 15.1 ms")


def test_reader_finds_body_mass_in_any_case(shared):
    """MOtoNMS Fast_Walking.c3d stores PROCESSING:BodyMass (not Plug-in Gait's Bodymass): 67 kg (CORPUS.tsv)."""
    from gaitlab.io.read import read_trial

    assert read_trial(shared("corpus", "motonms__Fast_Walking.c3d")).subject.mass == 67.0


def test_score_events_matches_misses_and_false_in_stance():
    """Plate events matched to the nearest marker event within 60 ms (signed error, ms); a marker event inside
    a clean plate stance (plate HS and TO), more than 60 ms from both ends, is false."""
    import pandas as pd

    ref = pd.DataFrame({"time": [1.0, 1.6, 2.1], "side": ["left", "left", "right"], "label": ["HS", "TO", "HS"],
                        "source": ["plate 0", "plate 0", "plate 1"]})
    det = pd.DataFrame({"time": [1.010, 1.3, 1.59, 2.3], "side": ["left", "left", "left", "right"],
                        "label": ["HS", "HS", "TO", "HS"], "source": "oconnor"})
    assert corpus.clean_stances(ref) == [("left", 1.0, 1.6)]
    s = corpus.score_events(ref, det)
    assert s["n_ref"] == 3 and s["HS_ms"] == [10.0] and s["TO_ms"] == [-10.0]
    assert s["missed"] == ["right HS at 2.100 s (plate 1, nearest +200 ms)"]
    assert s["false"] == ["left HS at 1.300 s inside the plate stance 1.000-1.600 s"]


def test_pig_miss_reasons_tell_ceiling_from_gaitlab():
    """A missed joint-side names gaitlab's r / RMS and the ceiling's; a ceiling missing the bar too is a 3-D
    effect — unless the other foot shares the plate, which is said instead —, one meeting it gaitlab's own error;
    a plate both feet stand on is named."""
    def chk(side, joint, stat, measured, ok, cr, crms):
        return {"name": f"Plug-in Gait {side} {joint} moment {stat} (PiG stance, PiG low-passed at gaitlab's cutoff)",
                "measured": measured, "pass": ok, "tolerance": 0.1, "ceiling_r": cr, "ceiling_rms_Nm_kg": crms,
                "ceiling_about": "X"}
    res = {"checks": [chk("left", "ankle", "r", 0.99, True, 1.0, 0.02),
                      chk("left", "ankle", "RMS", 0.05, True, 1.0, 0.02),
                      chk("right", "knee", "r", 0.5, False, 0.99, 0.05),
                      chk("right", "knee", "RMS", 0.3, False, 0.99, 0.05),
                      chk("right", "hip", "r", 0.8, False, 0.7, 0.3),
                      chk("right", "hip", "RMS", 0.3, False, 0.7, 0.3)]}
    why = corpus.pig_miss_reasons(res, ["plate 1: the left foot also stands on it (1.0-1.2 s), right"])
    assert set(why) == {"right knee", "right hip"}
    assert "gaitlab's own error" in why["right knee"] and "r 0.50" in why["right knee"]
    assert "shares the plate" in why["right hip"] and "also stands on it" in why["right hip"]
    assert "3-D effect" not in why["right hip"]
    assert "3-D effect" in corpus.pig_miss_reasons(res)["right hip"]
    why = corpus.pig_miss_reasons(res, [], {"right": [22, 86], "left": [80]}, {"right": 1, "left": 1})
    assert "2 runs (22, 86 frames)" in why["right knee"] and "gaitlab's own error" not in why["right knee"]
    assert corpus.pig_force_runs({"RGroundReactionForce": np.r_[np.zeros((5, 3)), np.ones((4, 3)), np.zeros((2, 3)),
                                                                np.ones((2, 3))]}) == {"right": [4]}
    sides = corpus.pig_sides(res)
    assert [sides[k]["ceiling_within"] for k in ("left ankle", "right knee", "right hip")] == [True, True, False]


def test_bar_totals_pool_events_and_list_misses():
    rows = [{"trial": "a", "joint_centre_n": 6, "joint_centre_pass": 5, "centre_median_mm": {"left knee": 7.0},
             "pig_sides": 6, "pig_sides_within": 6, "me_hs_ms": [10.0, -20.0], "me_to_ms": [5.0], "me_n_ref": 4,
             "me_found": 3, "me_false_n": 0, "clean_stance_feet": ["left", "right"], "clean_stance_full": ["left"]},
            {"trial": "b", "me_hs_ms": [-12.0], "me_to_ms": [], "me_n_ref": 1, "me_found": 1, "me_false_n": 1}]
    b = corpus.bar_totals(rows)
    assert b["centre_misses"] == ["a"] and b["pig_misses"] == [] and b["stance_misses"] == ["a"]
    assert (b["event_hs_median_abs_ms"], b["event_to_median_abs_ms"]) == (12.0, 5.0)
    assert (b["event_found"], b["event_plate_events"], b["event_false_in_stance"]) == (4, 5, 1)
    assert b["event_miss_trials"] == ["a", "b"]
