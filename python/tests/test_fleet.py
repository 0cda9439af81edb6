"""FleetEnv and FleetParallelEnv against PettingZoo's checkers, and the hard layer's switch."""

import pathlib

import numpy as np
import pytest
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test, seed_test

from safegpt.fleet import FleetEnv, FleetParallelEnv

ROOT = pathlib.Path(__file__).resolve().parents[2]
PAPER = ROOT / "scenarios" / "paper.scn"
TIGHT = ROOT / "scenarios" / "tight_battery.scn"


def test_the_aec_env_passes_the_api_test():
    api_test(FleetEnv(PAPER), num_cycles=1000)


def test_the_aec_env_passes_the_seed_test():
    seed_test(lambda: FleetEnv(PAPER), num_cycles=50)


def test_the_parallel_view_passes_its_api_and_seed_tests():
    parallel_api_test(FleetParallelEnv(PAPER, masked_action="replace"), num_cycles=1000)
    parallel_seed_test(lambda: FleetParallelEnv(PAPER, masked_action="replace"))


def play(env, seed, rng):
    env.reset(seed=seed)
    totals = {a: 0.0 for a in env.possible_agents}
    for agent in env.agent_iter():
        obs, reward, terminated, truncated, info = env.last()
        totals[agent] += reward
        if terminated or truncated:
            env.step(None)
            continue
        env.step(int(rng.choice(np.flatnonzero(info["action_mask"]))))
    return totals


def test_each_drone_gets_what_its_decisions_earned():
    env = FleetEnv(PAPER)
    totals = play(env, 3, np.random.default_rng(1))
    report = env.report()
    assert sum(totals.values()) == pytest.approx(
        report["policy_stats"]["learned"]["episode_return"], abs=1e-9)
    # Each drone earned +1 per package it delivered, less its kilometres and battery (and
    # 0.02 per hover step): a reward credited to the wrong drone would be off by whole units.
    for d in report["drones"]:
        mine = (d["deliveries"] - 0.05 * d["distance_m"] / 1000
                - d["energy_used_kwh"] / d["start_kwh"])
        assert -0.25 < totals[f"drone_{d['drone']}"] - mine <= 1e-9, d


def test_a_refused_action_keeps_the_decision_and_the_reward_owed():
    env = FleetEnv(PAPER, masked_action="raise")
    env.reset(seed=4)
    for _ in range(30):  # until the selected drone has reward waiting
        obs, reward, *_ , info = env.last()
        if reward != 0.0:
            break
        env.step(0)
    agent, (obs, reward, _, _, info) = env.agent_selection, env.last()
    assert reward != 0.0
    n = int(info["action_mask"].sum())
    with pytest.raises(ValueError, match="masked"):
        env.step(n)
    assert env.agent_selection == agent and env.last()[1] == reward
    env.step(0)


def test_without_the_hard_layer_unsafe_picks_are_flown_and_counted():
    flown = {}
    for hard_layer in [True, False]:
        ledgers = []
        for seed in range(1, 4):
            env = FleetEnv(TIGHT, hard_layer=hard_layer)
            play(env, seed, np.random.default_rng(seed))
            ledgers.append(sum(env.report()["safety"].values()))
        flown[hard_layer] = ledgers
    assert flown[True] == [0, 0, 0]
    assert all(n > 0 for n in flown[False]), flown


def test_the_parallel_view_acts_for_one_drone_per_step():
    env = FleetParallelEnv(PAPER)
    obs, infos = env.reset(seed=2)
    acting = [a for a, i in infos.items() if i["acting"]]
    assert acting == [env.acting_agent]
    assert all(infos[a]["action_mask"].sum() == 0 for a in env.agents if a != env.acting_agent)
    with pytest.raises(KeyError, match="decides this step"):
        env.step({a: 0 for a in env.agents if a != env.acting_agent})
    steps = 0
    while env.agents:
        obs, rewards, terms, truncs, infos = env.step({a: 0 for a in env.agents})
        steps += 1
    assert steps > 100
    with pytest.raises(RuntimeError, match="terminated"):
        env.step({})
    assert env.report()["end_reason"] in ("all_served", "horizon")
