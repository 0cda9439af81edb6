"""Switching a scenario's policy from Python, and scenarios given as paths.

A scenario written for one policy (`gpt_only` with `temperature = 0.2`) flown by another
(`greedy`, or `rl_only` in the fleet environment): the keys the new policy does not take are
left out with a `safegpt.ParamWarning`, as `safegpt run --set policy=...` warns on stderr.
Parameters that genuinely cannot serve the policy raise when the environment is built, not
at its first `reset`."""

import json
import os
import pathlib
import warnings

import pytest

import safegpt
from safegpt.envs import ShieldEnv, ShieldVectorEnv
from safegpt.fleet import FleetEnv, FleetParallelEnv
from safegpt.agents import BuiltinAgent

ROOT = pathlib.Path(__file__).resolve().parents[2]
PAPER = ROOT / "scenarios" / "paper.scn"
GPT_ONLY = ROOT / "tests" / "scn" / "policy_switch" / "gpt_only_temperature.scn"
UNDER_GREEDY = ROOT / "tests" / "scn" / "policy_params" / "param_under_greedy.scn"


class Strpath(os.PathLike):
    """An os.PathLike that is not a pathlib.Path."""

    def __init__(self, p):
        self.p = str(p)

    def __fspath__(self):
        return self.p


def test_every_function_that_takes_a_scenario_takes_a_path(tmp_path):
    s = safegpt.Scenario.load(PAPER)
    expected = safegpt.run(s, policy="planner", seed=3)
    for given in [str(PAPER), PAPER, Strpath(PAPER)]:
        assert safegpt.run(given, policy="planner", seed=3) == expected
        table = safegpt.compare(given, ["greedy"], [1], frame=False)
        assert table["summary"][0]["policy"] == "greedy"
        env = ShieldEnv(given, policy="rl_only")
        env.reset(seed=1)
        BuiltinAgent(given, policy="rl_only")
        ShieldVectorEnv(given, num_envs=2, policy="rl_only").reset(seed=1)
        FleetEnv(given).reset(seed=1)
        FleetParallelEnv(given).reset(seed=1)
    rows = safegpt.sweep(Strpath(ROOT / "scenarios" / "paper.scn"), tmp_path / "out",
                         axes=["fleet.size=3,4"], frame=False)
    assert len(rows) == 2
    with pytest.raises(TypeError, match="path of a .scn file"):
        safegpt.run(42)
    with pytest.raises(safegpt.ScenarioError):
        safegpt.run(ROOT / "no_such.scn")


def test_run_with_another_policy_warns_and_ignores_its_keys():
    s = safegpt.Scenario.load(GPT_ONLY)
    assert s.policy == "gpt_only"
    with pytest.warns(safegpt.ParamWarning, match="`temperature`.*not of `greedy`"):
        switched = safegpt.run(s, policy="greedy", seed=2)
    # The run is the greedy run of the same world.
    with pytest.warns(safegpt.ParamWarning):
        loaded = safegpt.Scenario.load(GPT_ONLY, set={"policy": "greedy"})
    assert loaded.policy == "greedy"
    assert switched == safegpt.run(loaded, seed=2)
    # The original scenario keeps its policy and key.
    assert s.policy == "gpt_only"
    assert json.loads(s.to_json())["policy"]["params"] == {"temperature": 0.2}
    # The setter switches too.
    with pytest.warns(safegpt.ParamWarning):
        s.policy = "greedy"
    assert json.loads(s.to_json())["policy"] == {"name": "greedy", "params": {}}


def test_a_file_naming_greedy_with_temperature_is_still_an_error():
    with pytest.raises(safegpt.ScenarioError, match="temperature"):
        safegpt.Scenario.load(UNDER_GREEDY)
    with pytest.raises(safegpt.ScenarioError, match="temperature"):
        safegpt.Scenario.load(UNDER_GREEDY, set={"policy": "greedy"})


def test_the_fleet_env_flies_a_scenario_written_for_another_policy():
    with pytest.warns(safegpt.ParamWarning, match="`temperature`.*not of `rl_only`"):
        env = FleetEnv(GPT_ONLY)
    env.reset(seed=1)
    for agent in env.agent_iter():
        obs, reward, terminated, truncated, info = env.last()
        env.step(None if terminated or truncated else 0)
    assert env.report()["policy"] == "rl_only"
    with pytest.warns(safegpt.ParamWarning):
        FleetParallelEnv(GPT_ONLY).reset(seed=1)


def test_bad_parameters_fail_at_construction_not_at_reset():
    missing = '"no_such_checkpoint.json"'
    for make in [lambda: FleetEnv(PAPER, set={"policy": "rl_only", "policy.checkpoint": missing}),
                 lambda: ShieldEnv(PAPER, set={"policy": "safegpt",
                                               "policy.checkpoint": missing}),
                 lambda: ShieldVectorEnv(PAPER, num_envs=2,
                                         set={"policy": "rl_only",
                                              "policy.checkpoint": missing})]:
        with pytest.raises(safegpt.EpisodeError, match="no_such_checkpoint"):
            make()
    # A value out of range is the scenario's error, at load.
    with pytest.raises(safegpt.ScenarioError, match="override_threshold"):
        FleetEnv(PAPER, set={"policy": "rl_only", "policy.override_threshold": -1})


def test_no_warning_without_a_switch():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        s = safegpt.Scenario.load(GPT_ONLY)
        s.policy = "gpt_only"
        ShieldEnv(PAPER, policy="rl_only")


def test_run_answers_cassette_misses_with_the_stand_in_when_asked():
    cassette = ROOT / "tests" / "cassettes" / "paper_gpt_only_smollm2_cached_s1.jsonl"
    config = ROOT / "configs" / "smollm2_cached.toml"
    profile = ROOT / "configs" / "smollm2_profile.toml"
    s = safegpt.Scenario.load(PAPER, set={"policy": "gpt_only"})
    # Seed 2 was not recorded: strict replay stops, the stand-in answers.
    with pytest.raises(safegpt.EpisodeError, match="no recorded reply"):
        safegpt.run(s, seed=2, cassette=cassette, config=config)
    a = safegpt.run(s, seed=2, cassette=cassette, config=config,
                    on_cassette_miss="stand_in", stand_in=profile)
    assert a == safegpt.run(s, seed=2, cassette=cassette, config=config,
                            on_cassette_miss="stand_in", stand_in=profile)
    assert a["policy_stats"]["backend_stats"]["stand_in_answers"] > 0
    # The recorded seed replays whole: nothing for the stand-in, strict replay's report but
    # for the backend's name and the count.
    strict = safegpt.run(s, seed=1, cassette=cassette, config=config)
    lenient = safegpt.run(s, seed=1, cassette=cassette, config=config,
                          on_cassette_miss="stand_in", stand_in=profile)
    assert lenient["policy_stats"]["backend_stats"]["stand_in_answers"] == 0
    for r in (strict, lenient):
        r["policy_stats"].pop("backend")
        r["policy_stats"]["backend_stats"].pop("stand_in_answers", None)
        r["policy_stats"]["backend_stats"].pop("stand_in", None)
    assert strict == lenient
