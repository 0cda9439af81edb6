"""The Python package against the engine: loading, diagnostics, episodes, faults."""

import json
import os
import pathlib
import subprocess

import pytest

import safegpt
from safegpt import _native

ROOT = pathlib.Path(__file__).resolve().parents[2]
PAPER = ROOT / "scenarios" / "paper.scn"


def test_a_scenario_loads_with_overrides():
    s = safegpt.Scenario.load(PAPER, set={"fleet.size": 5, "policy": "planner"})
    assert s.name == "paper"
    assert s.policy == "planner"
    assert len(s.source_hash) == 64
    assert json.loads(s.to_json())["name"] == "paper"


def test_a_bad_scenario_raises_with_file_line_and_column():
    bad = ROOT / "tests" / "scn" / "policy_params" / "planner_hold_too_long.scn"
    with pytest.raises(safegpt.ScenarioError) as caught:
        safegpt.Scenario.load(bad)
    e = caught.value
    assert e.file.endswith("planner_hold_too_long.scn")
    assert (e.line, e.column) == (7, 16)
    assert "dispatch.hold" in e.message
    assert e.problems[0]["code"] == "scn::policy::invalid_param"
    assert "2 h" in str(e)  # the rendered diagnostics quote the line


def test_a_bad_override_is_a_scenario_error():
    with pytest.raises(safegpt.ScenarioError):
        safegpt.Scenario.load(PAPER, set={"fleet.sise": 5})


def test_an_episode_report_is_a_dict_and_the_same_on_every_run():
    s = safegpt.Scenario.load(PAPER)
    a = safegpt.run(s, policy="planner", seed=3)
    b = safegpt.run(s, policy="planner", seed=3)
    assert a == b
    assert a["delivered"] == 100
    assert a["safety"]["lost"] == 0
    c = safegpt.run(s, policy="planner", seed=4)
    assert c["closed_trip_distance_m"] != a["closed_trip_distance_m"]


def test_overrides_change_the_episode():
    small = safegpt.Scenario.load(PAPER, set={"fleet.size": 3})
    report = safegpt.run(small, policy="greedy")
    assert len(report["drones"]) == 3


def test_an_unknown_policy_is_a_value_error():
    s = safegpt.Scenario.load(PAPER)
    with pytest.raises(ValueError, match="unknown policy"):
        safegpt.run(s, policy="gredy")
    with pytest.raises(ValueError):
        s.policy = "nope"
    assert "safegpt" in safegpt.policy_names()


def test_a_rust_panic_becomes_a_python_exception():
    with pytest.raises(BaseException) as caught:
        _native._panic_for_tests()
    assert "provoked" in str(caught.value)


@pytest.mark.skipif("SAFEGPT_BIN" not in os.environ, reason="SAFEGPT_BIN not set")
def test_the_report_is_the_one_safegpt_run_writes(tmp_path):
    out = tmp_path / "run"
    subprocess.run(
        [os.environ["SAFEGPT_BIN"], "run", str(PAPER), "--policy", "safegpt",
         "--seed", "2", "--out", str(out)],
        check=True, capture_output=True, cwd=ROOT,
    )
    cli = json.loads((out / "report.json").read_text())
    ours = safegpt.run(safegpt.Scenario.load(PAPER), policy="safegpt", seed=2)
    assert ours == cli


def test_compare_gives_the_clis_tables_as_rows(tmp_path):
    s = safegpt.Scenario.load(PAPER)
    out = safegpt.compare(s, ["greedy", "planner"], seeds=[1, 2], frame=False)
    summary = {row["policy"]: row for row in out["summary"]}
    assert set(summary) == {"greedy", "planner"}
    assert summary["planner"]["closed_distance_km"] < summary["greedy"]["closed_distance_km"]
    assert summary["greedy"]["n"] == 2 and "closed_distance_km_ci95" in summary["greedy"]
    assert len(out["episodes"]) == 4
    # The episodes are the ones `run` flies.
    greedy_1 = next(r for r in out["episodes"] if r["policy"] == "greedy" and r["seed"] == 1)
    report = safegpt.run(s, policy="greedy", seed=1)
    assert greedy_1["delivered"] == report["delivered"]
    assert out["comparison"]["seeds"] == [1, 2]
    # Thread count does not matter.
    again = safegpt.compare(s, ["greedy", "planner"], seeds=[1, 2], frame=False, jobs=1)
    assert again["episodes"] == out["episodes"]
    with pytest.raises(ValueError, match="unknown policy"):
        safegpt.compare(s, ["nobody"], seeds=[1])


def test_sweep_runs_the_declared_sweep_into_a_folder(tmp_path):
    rows = safegpt.sweep(ROOT / "scenarios" / "fleet_sweep.scn", tmp_path / "out",
                         axes=["seed=[1]"], frame=False)
    assert rows and all("id" in r and "success_rate" in r for r in rows)
    assert (tmp_path / "out" / "manifest.json").exists()
    with pytest.raises(safegpt.ScenarioError):
        safegpt.sweep(PAPER, tmp_path / "bad", set={"fleet.sise": 2}, frame=False)
