"""Typed results of the ingest, phases, stiffness and echo stages and of ``gaitlab echo predict`` (issue 15: one
result dataclass per stage).

Each stage is run on the embedded demo walk (``data/demo/walk.c3d``) into a temporary folder; then, for
its result class:

* round trip: ``Result.read(results.json).to_json()`` is the file, byte for byte, and ``from_json`` of that
  text gives an equal object (the result written by the stage is the result read back);
* the halves: ``parameters()`` holds what the stage was asked (``input`` ...), ``results()`` what it found;
* schema validation: the file validates against ``docs/results.schema.json`` ``$defs/<kind>``; the same
  object with a required key removed, or a key of the wrong type, is refused with an
  :class:`~gaitlab.errors.InputError` naming the key; an unknown key is refused by name;
* the CLI prints the file the stage wrote (``--json``) and reads it back through the class.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from gaitlab.errors import InputError
from gaitlab.results import StageResult
from gaitlab.results.echo import EchoPredictResult, EchoResult
from gaitlab.results.ingest import IngestResult
from gaitlab.results.phases import PhasesResult
from gaitlab.results.stiffness import StiffnessResult

ROOT = Path(__file__).resolve().parent.parent
DEMO = ROOT / "data" / "demo" / "walk.c3d"
#: Echo settings that keep the stage's code paths (training, baselines, figures) but train briefly.
ECHO_QUICK = {"max_epochs": 5, "window_sweep": (), "learning_curve": ()}


@pytest.fixture(scope="module")
def outputs(tmp_path_factory) -> dict[str, Path]:
    from gaitlab.stages import echo, ingest, phases, stiffness

    out = tmp_path_factory.mktemp("stage_results")
    ingest.run(DEMO, out / "ingest", figures=True)  # the overview figure is drawn on request only
    phases.run(out / "ingest", out / "phases")
    stiffness.run(out / "ingest", out / "stiffness")
    echo.run(out / "ingest", out / "echo", **ECHO_QUICK)
    echo.predict(out / "echo" / "echo_model.npz", DEMO, out / "echo_predict")
    return {k: out / k / "results.json" for k in ("ingest", "phases", "stiffness", "echo", "echo_predict")}


CASES = [("ingest", IngestResult, "frames", "point_rate"), ("phases", PhasesResult, "sides", "events_method"),
         ("stiffness", StiffnessResult, "mass", "theta0"), ("echo", EchoResult, "rmse_deg", "config"),
         ("echo_predict", EchoPredictResult, "same_recording", "rmse_deg")]


@pytest.mark.parametrize("stage,cls,result_key,other_key", CASES, ids=[c[0] for c in CASES])
def test_round_trip_is_the_file(outputs, stage, cls, result_key, other_key):
    text = outputs[stage].read_text(encoding="utf-8")
    res = cls.read(outputs[stage])
    assert isinstance(res, cls) and isinstance(res, StageResult)
    assert res.to_json() == text
    again = cls.from_json(res.to_json())
    assert again.to_json() == text
    assert json.loads(text) == res.to_dict()


@pytest.mark.parametrize("stage,cls,result_key,other_key", CASES, ids=[c[0] for c in CASES])
def test_parameters_and_results_halves(outputs, stage, cls, result_key, other_key):
    res = cls.read(outputs[stage])
    assert "input" in res.parameters() and "input" not in res.results()
    assert result_key in res.results() and result_key not in res.parameters()
    assert {"checks", "warnings", "figures", "tables"} <= set(res.results())
    assert Path(res.parameters()["input"]).name in ("walk.c3d", "ingest")


@pytest.mark.parametrize("stage,cls,result_key,other_key", CASES, ids=[c[0] for c in CASES])
def test_schema_refuses_a_missing_or_mistyped_key(outputs, stage, cls, result_key, other_key):
    data = json.loads(outputs[stage].read_text(encoding="utf-8"))
    assert cls.schema_errors(data) == []
    missing = {k: v for k, v in data.items() if k != result_key}
    with pytest.raises(InputError, match=f"missing required key '{result_key}'") as ei:
        cls.from_dict(missing, outputs[stage])
    assert str(outputs[stage]) in str(ei.value)
    with pytest.raises(InputError, match=f"\\$.{other_key}: expected"):
        cls.from_dict({**data, other_key: ["not", "this"]}, outputs[stage])
    with pytest.raises(InputError, match="'surprise'"):
        cls.from_dict({**data, "surprise": 1}, outputs[stage])


def test_ingest_result_values(outputs):
    res = IngestResult.read(outputs["ingest"])
    assert res.format_ == "c3d" and res.frames_ > 0 and res.point_rate_ > 0
    assert abs(res.duration_s_ - res.frames_ / res.point_rate_) < 1e-9
    assert res.figures_ == [{"file": "ingest_overview.png", "caption": res.figures_[0]["caption"]}]
    assert res.tables_[0]["file"] == "gaps.csv"
    assert set(res.gaps_) == set(res.markers_)


def test_stiffness_sides_are_fields(outputs):
    res = StiffnessResult.read(outputs["stiffness"])
    sides = [s for s in ("left", "right") if s in res.results()]
    assert sides, "the demo walk has accepted stances"
    for s in sides:
        assert set(res.results()[s]["regression"]) >= {"CP", "CD", "PP"}


def test_echo_result_summary_fields(outputs):
    res = EchoResult.read(outputs["echo"])
    assert res.baselines_.keys() == {"phase_shift_rmse_deg", "ridge_rmse_deg"}
    assert res.n_test_ > 0 and res.rmse_deg_ > 0 and res.config["window"] >= 2
    assert res.model_ == {"npz": "echo_model.npz", "json": "echo_model.json"}
    assert "recordings" not in res.results()  # one recording: the per-recording keys are left out


def test_echo_predict_result_fields(outputs, tmp_path):
    """``gaitlab echo predict`` scores the whole recording (``n_train`` 0) and prints the file it wrote."""
    from click.testing import CliRunner

    from gaitlab.cli import cli

    res = EchoPredictResult.read(outputs["echo_predict"])
    assert res.n_train_ == 0 and res.n_test_ > 0 and res.rmse_deg_ > 0
    assert res.baselines_.keys() == {"phase_shift_rmse_deg", "ridge_rmse_deg"}
    assert [f["file"] for f in res.figures_] == ["echo_test.png"] and res.tables_[0]["file"] == "estimates.csv"
    assert json.loads(outputs["echo_predict"].read_text())["stage"] == "echo-predict"
    model = outputs["echo"].parent / "echo_model.npz"
    r = CliRunner().invoke(cli, ["echo", "predict", str(model), str(DEMO), "-o", str(tmp_path / "p"), "--json"])
    assert r.exit_code == 0, r.output
    assert r.output == (tmp_path / "p" / "results.json").read_text(encoding="utf-8")
    assert EchoPredictResult.read(tmp_path / "p" / "results.json") == res


def test_cli_json_prints_the_file(outputs, tmp_path):
    from click.testing import CliRunner

    from gaitlab.cli import cli

    runner = CliRunner()
    r = runner.invoke(cli, ["ingest", str(DEMO), "-o", str(tmp_path / "i"), "--json"])
    assert r.exit_code == 0, r.output
    assert r.output == (tmp_path / "i" / "results.json").read_text(encoding="utf-8")
    r = runner.invoke(cli, ["phases", str(tmp_path / "i"), "-o", str(tmp_path / "p")])
    assert r.exit_code == 0, r.output
    assert f"wrote {tmp_path / 'p'}/results.json" in r.output
    r = runner.invoke(cli, ["stiffness", str(tmp_path / "i"), "-o", str(tmp_path / "s"), "--json"])
    assert r.exit_code == 0, r.output
    assert json.loads(r.output) == json.loads((tmp_path / "s" / "results.json").read_text(encoding="utf-8"))


def test_cli_mos_text_with_a_single_step(shared, tmp_path):
    """One step per side: the SD is null in results.json and 'n/a' in the text (was a TypeError crash)."""
    from click.testing import CliRunner

    from gaitlab.cli import cli

    p = shared("kineticstoolkit", "Qualisys.c3d")
    r = CliRunner().invoke(cli, ["stability", "mos", str(p), "-o", str(tmp_path / "m"), "--no-figures"])
    assert r.exit_code == 0, r.output
    assert "MoS_ML" in r.output and "± n/a m" in r.output and "(1 steps)" in r.output
