"""ShieldEnv, SafetyShieldEnv and ShieldVectorEnv: the official checker, seeding,
determinism, the report against `safegpt run`, the reward and cost bookkeeping, and bad input."""

import pathlib

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import safegpt
from safegpt.agents import BuiltinAgent, RandomAgent
from safegpt.envs import SafetyShieldEnv, ShieldEnv, ShieldVectorEnv

ROOT = pathlib.Path(__file__).resolve().parents[2]
PAPER = ROOT / "scenarios" / "paper.scn"


def rollout(env, agent, seed):
    obs, info = env.reset(seed=seed)
    total, costs, steps = info["reward"], np.zeros(len(env.cost_names)), 0
    while True:
        obs, reward, terminated, truncated, info = env.step(agent.act(obs, info))
        total += reward
        costs += [info["costs"][c] for c in env.cost_names]
        steps += 1
        assert obs in env.observation_space
        if terminated or truncated:
            return total, costs, steps, info


@pytest.mark.parametrize("masked_action", ["replace", "raise"])
def test_the_gymnasium_checker_passes(masked_action):
    env = ShieldEnv(PAPER, masked_action=masked_action)
    if masked_action == "raise":
        # check_env steps with unmasked samples; with "raise" a masked one must raise.
        with pytest.raises(ValueError, match="masked"):
            env.reset(seed=123)
            env.step(env.max_candidates - 1)
        env.action_space = MaskedSampling(env)
    check_env(env, skip_render_check=True)


class MaskedSampling(gym.spaces.Discrete):
    """A Discrete space that samples admissible candidates only (for check_env under "raise")."""

    def __init__(self, env):
        super().__init__(env.max_candidates)
        self.env = env

    def sample(self, mask=None, probability=None):
        return super().sample(mask=self.env.action_masks().astype(np.int8))


def test_the_registered_env_makes_and_checks():
    env = gym.make("safegpt/Shield-v0", masked_action="replace")
    check_env(env.unwrapped, skip_render_check=True)
    assert env.spec.id == "safegpt/Shield-v0"


def test_the_default_construction_passes_the_standard_checker():
    # Gymnasium's own checker samples Discrete(max_candidates) without the mask: the default
    # replaces a masked pick instead of raising.
    check_env(ShieldEnv(str(PAPER)), skip_render_check=True)
    check_env(ShieldEnv(PAPER), skip_render_check=True)


def test_gymnasium_make_with_defaults_passes_the_standard_checker():
    # `import safegpt` registers the ids; the module-qualified id imports them itself.
    for env_id in ["safegpt/Shield-v0", "safegpt.envs:safegpt/Shield-v0"]:
        env = gym.make(env_id, scenario=PAPER)
        assert env.spec.id == "safegpt/Shield-v0"
        check_env(env.unwrapped, skip_render_check=True)
        obs, info = env.reset(seed=2)
        # Through the wrappers gym.make adds (the passive checker, order enforcing) too.
        for _ in range(50):
            obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
            assert obs in env.observation_space
            if terminated:
                obs, info = env.reset()
        env.close()


def test_a_masked_pick_is_replaced_deterministically_and_flagged():
    env = ShieldEnv(PAPER)
    obs, info = env.reset(seed=1)
    replaced = 0
    while True:
        n = int(info["action_mask"].sum())
        pick = n if n < env.max_candidates else 0
        proposal = info["proposal"]
        obs, reward, terminated, _, info = env.step(pick)
        if pick >= n:
            replaced += 1
            assert info["masked_action_replaced"] and info["replaced"]
            assert info["masked_action"] == pick
            # What ran: the GPT's proposal when it survived the hard layer, else candidate 0.
            assert info["replaced_by"] == (proposal if proposal >= 0 else 0)
        else:
            assert not info["masked_action_replaced"] and "masked_action" not in info
        if terminated:
            break
    assert replaced > 10
    assert info["replaced_total"] == replaced
    # The replaced picks fly what the replacement names: the same episode as picking it.
    first = env.report()
    env.reset(seed=1)
    obs, info = env.reset(seed=1)
    while True:
        proposal = info["proposal"]
        n = int(info["action_mask"].sum())
        pick = (proposal if proposal >= 0 else 0) if n < env.max_candidates else 0
        obs, _, terminated, _, info = env.step(pick)
        if terminated:
            break
    assert env.report() == first


def test_the_masked_penalty_is_optional_and_only_on_replaced_steps():
    def rewards(penalty):
        env = ShieldEnv(PAPER, masked_penalty=penalty)
        obs, info = env.reset(seed=4)
        out = []
        while True:
            obs, reward, terminated, _, info = env.step(env.max_candidates - 1)
            out.append((reward, info["masked_action_replaced"]))
            if terminated:
                return out
    plain, penalised = rewards(0.0), rewards(0.5)
    assert any(r for _, r in plain)
    for (a, ra), (b, rb) in zip(plain, penalised):
        assert ra == rb
        assert b == pytest.approx(a - 0.5 if ra else a, abs=1e-12)


def test_masked_action_raise_is_still_an_option():
    env = ShieldEnv(PAPER, masked_action="raise")
    obs, info = env.reset(seed=1)
    n = int(info["action_mask"].sum())
    with pytest.raises(ValueError, match="masked") as raised:
        env.step(n)
    # The valid indices as they are (0 to n - 1), not a range that reads as including n.
    if n > 1:
        assert f"{n} candidates, indices 0 to {n - 1}" in str(raised.value)
    else:
        assert "1 candidate, index 0" in str(raised.value)
    env.step(0)


def test_candidate_actions_name_sectors_and_keep_their_index():
    env = ShieldEnv(PAPER, policy="rl_only")
    obs, info = env.reset(seed=1)
    seen = False
    while not seen:
        if info["kind"] == "sector":
            by_name = env.candidate_actions()
            by_index = env.candidate_actions(names=False)
            assert len(by_name) == len(by_index) == int(info["action_mask"].sum())
            for a, b in zip(by_name, by_index):
                if a.startswith("go_to_sector("):
                    name = a[len("go_to_sector("):-1]
                    assert not name.isdigit(), a
                    seen = True
                    assert b == f"go_to_sector({sector_index(env, name)})"
                else:
                    assert a == b
        obs, _, terminated, _, info = env.step(0)
        assert not terminated
    assert seen


def sector_index(env, name):
    import json
    sectors = json.loads(env.scenario.to_json())["world"]["sectors"]
    return [s["name"] for s in sectors].index(name)


def test_a_cassette_miss_is_answered_by_the_stand_in_when_asked():
    checkpoint = ROOT / "tests" / "cassettes" / "paper_safegpt_smollm2.checkpoint.json"
    s = safegpt.Scenario.load(PAPER, set={"policy": "safegpt",
                                          "policy.checkpoint": f'"{checkpoint}"'})
    cassette = ROOT / "tests" / "cassettes" / "paper_safegpt_smollm2.jsonl"
    config = ROOT / "configs" / "smollm2.toml"
    profile = ROOT / "configs" / "smollm2_profile.toml"
    # Strict replay (the default): the random agent's picks leave the recording.
    env = ShieldEnv(s, cassette=cassette, config=config)
    with pytest.raises(safegpt.EpisodeError, match="no recorded reply"):
        rollout(env, RandomAgent(3), 1)
    # With the fitted stand-in answering the misses the episode finishes, counted.
    def episode():
        env = ShieldEnv(s, cassette=cassette, config=config, on_cassette_miss="stand_in",
                        stand_in=profile)
        total, *_ = rollout(env, RandomAgent(3), 1)
        return total, env.report()
    (total, report), (total2, report2) = episode(), episode()
    assert (total, report) == (total2, report2)
    stats = report["policy_stats"]["backend_stats"]
    assert 0 < stats["stand_in_answers"] < stats["calls"], stats
    assert report["policy_stats"]["backend"].endswith("replay+stand_in")
    # Our agent stays on the recording: no stand-in answer, the strict episode.
    env = ShieldEnv(s, cassette=cassette, config=config, on_cassette_miss="stand_in",
                    stand_in=profile)
    rollout(env, BuiltinAgent(env), 1)
    assert env.report()["policy_stats"]["backend_stats"]["stand_in_answers"] == 0
    with pytest.raises(ValueError, match="on_cassette_miss"):
        ShieldEnv(s, cassette=cassette, config=config, on_cassette_miss="guess")
    with pytest.raises(ValueError, match="stand_in"):
        ShieldEnv(s, cassette=cassette, config=config, stand_in=profile)


def test_our_agent_through_the_env_gives_safegpt_runs_report():
    s = safegpt.Scenario.load(PAPER)
    for policy in ["safegpt", "rl_only"]:
        for seed in [1, 2]:
            env = ShieldEnv(s, policy=policy)
            total, costs, steps, last = rollout(env, BuiltinAgent(env), seed)
            report = env.report()
            assert report == safegpt.run(s, policy=policy, seed=seed)
            learned = report["policy_stats"]["learned"]
            assert total == pytest.approx(learned["episode_return"], abs=1e-9)
            assert list(costs) == pytest.approx(
                [learned["episode_cost"].get(c, 0.0) for c in env.cost_names], abs=1e-9)
            assert last["safety"] == report["safety"]
            assert steps <= learned["decisions"]


def test_an_other_agent_changes_the_episode():
    env = ShieldEnv(PAPER)
    total_ours, *_ = rollout(env, BuiltinAgent(env), 1)
    ours = env.report()
    total_random, *_ = rollout(env, RandomAgent(0), 1)
    theirs = env.report()
    assert theirs["total_distance_m"] != ours["total_distance_m"]
    assert total_random != total_ours
    # Whatever the agent picks, the hard layer's guarantee holds.
    assert sum(theirs["safety"].values()) == 0


def test_seeding_is_deterministic_and_seeds_differ():
    env = ShieldEnv(PAPER)
    def summary(seed):
        total, costs, steps, _ = rollout(env, RandomAgent(5), seed)
        return total, list(costs), steps, env.report()

    a, b, c = summary(7), summary(7), summary(8)
    assert a == b
    assert a != c
    # Without a seed the next one comes from the env's generator, seeded by the last reset.
    env.reset(seed=11)
    _, i1 = env.reset()
    env.reset(seed=11)
    _, i2 = env.reset()
    assert i1["seed"] == i2["seed"]


def test_the_hard_layer_override_and_the_proposal_are_reported():
    env = ShieldEnv(PAPER, set={"policy": "safegpt", "policy.hallucination.duplicate_visit": 0.3})
    obs, info = env.reset(seed=1)
    overrides, proposals = 0, 0
    agent = BuiltinAgent(env)
    while True:
        proposals += info["proposal"] >= 0
        overrides += info["hard_override"]
        if info["proposal"] >= 0:
            assert obs[info["proposal"], 12] == 1.0
        obs, _, terminated, _, info = env.step(agent.act(obs, info))
        if terminated:
            break
    assert overrides > 0 and proposals > 0
    assert env.report()["policy_stats"]["overrides"]["rule"] >= overrides


def test_rl_only_has_no_proposals():
    env = ShieldEnv(PAPER, policy="rl_only")
    obs, info = env.reset(seed=1)
    assert info["proposal"] == -1 and not info["hard_override"]


def test_the_safety_view_returns_the_cost_in_the_step():
    env = SafetyShieldEnv(PAPER)
    obs, info = env.reset(seed=3)
    out = env.step(0)
    assert len(out) == 6
    obs, reward, cost, terminated, truncated, info = out
    assert cost == info["cost"] == sum(info["costs"].values())


def test_bad_actions_raise_clear_exceptions():
    env = ShieldEnv(PAPER, masked_action="raise")
    with pytest.raises(RuntimeError, match="before reset"):
        env.step(0)
    obs, info = env.reset(seed=1)
    n = int(info["action_mask"].sum())
    with pytest.raises(ValueError, match="masked"):
        env.step(n)
    with pytest.raises(IndexError, match="outside the action space"):
        env.step(env.max_candidates)
    with pytest.raises(IndexError, match="outside the action space"):
        env.step(-1)
    with pytest.raises(TypeError):
        env.step(0.5)
    # The decision is still pending after a refused action.
    env.step(0)
    rollout_to_end(env)
    with pytest.raises(RuntimeError, match="terminated"):
        env.step(0)
    env.reset(seed=1)  # and a reset starts again


def rollout_to_end(env):
    while True:
        _, _, terminated, _, _ = env.step(0)
        if terminated:
            return


def test_bad_construction_raises():
    with pytest.raises(ValueError, match="no learned layer"):
        ShieldEnv(PAPER, policy="greedy")
    with pytest.raises(ValueError, match="masked_action"):
        ShieldEnv(PAPER, masked_action="ignore")
    with pytest.raises(safegpt.ScenarioError):
        ShieldEnv(PAPER, set={"fleet.sise": 3})
    with pytest.raises(safegpt.EpisodeError, match="cassette"):
        ShieldEnv(PAPER, cassette=str(ROOT / "no_such_cassette.jsonl")).reset(seed=1)
    # Python runs offline: a server config without a cassette is refused up front.
    with pytest.raises(ValueError, match="offline"):
        ShieldEnv(PAPER, config=str(ROOT / "configs" / "smollm2.toml"))


def test_a_real_model_cassette_replays_through_the_env():
    checkpoint = ROOT / "tests" / "cassettes" / "paper_safegpt_smollm2.checkpoint.json"
    s = safegpt.Scenario.load(PAPER, set={"policy": "safegpt",
                                          "policy.checkpoint": f'"{checkpoint}"'})
    cassette = ROOT / "tests" / "cassettes" / "paper_safegpt_smollm2.jsonl"
    config = ROOT / "configs" / "smollm2.toml"
    env = ShieldEnv(s, cassette=str(cassette), config=str(config))
    rollout(env, BuiltinAgent(env), 1)
    report = env.report()
    assert report["end_reason"] == "all_served"
    assert report == safegpt.run(s, seed=1, cassette=str(cassette), config=str(config))


def test_the_vector_env_matches_single_envs_at_any_worker_count():
    runs = {}
    for workers in [1, 2, 3]:
        v = ShieldVectorEnv(PAPER, num_envs=5, policy="rl_only", workers=workers)
        obs, info = v.reset(seed=10)
        trace, reports = [], []
        for _ in range(400):
            actions = np.zeros(5, dtype=np.int64)
            obs, reward, term, trunc, info = v.step(actions)
            trace.append((obs.copy(), reward.copy(), term.copy(), info["cost"].copy()))
            reports += info["reports"]
        runs[workers] = (trace, reports)
    for w in [2, 3]:
        for (a, b) in zip(runs[1][0], runs[w][0]):
            for x, y in zip(a, b):
                assert np.array_equal(x, y)
        assert runs[1][1] == runs[w][1]
    # The first finished episode of env 2 is seed 12, as a single env flies it.
    i, report = next(r for r in runs[1][1] if r[0] == 2)
    single = ShieldEnv(PAPER, policy="rl_only")
    single.reset(seed=12)
    rollout_to_end(single)
    assert report == single.report()
    # Its next episode has seed 12 + num_envs.
    seeds_of_env_2 = [r["seed"] for i, r in runs[1][1] if i == 2]
    assert seeds_of_env_2[:2] == [12, 17]


def test_the_vector_env_meters_each_episode_as_its_report():
    n = 4
    v = ShieldVectorEnv(PAPER, num_envs=n, policy="safegpt", masked_action="replace")
    obs, info = v.reset(seed=30)
    names = ["battery_margin", "sector_imbalance", "inefficient_route", "no_progress", "lateness"]
    ret, cost = np.zeros(n), np.zeros((n, len(names)))
    checked, replaced = 0, 0
    rng = np.random.default_rng(0)
    while checked < 6:
        # Some out-of-mask picks, which "replace" runs as candidate 0.
        actions = rng.integers(0, v.single_action_space.n, size=n)
        obs, reward, term, trunc, info = v.step(actions)
        replaced += int(info["replaced"].sum())
        ret += reward
        cost += info["costs"]
        for i, report in info["reports"]:
            learned = report["policy_stats"]["learned"]
            assert ret[i] == pytest.approx(learned["episode_return"], abs=1e-9)
            assert list(cost[i]) == pytest.approx(
                [learned["episode_cost"].get(c, 0.0) for c in names],
                abs=1e-9)
            assert sum(report["safety"].values()) == 0
            checked += 1
        ret[term] = info["reset_reward"][term]
        cost[term] = 0.0
    assert replaced > 0


def test_the_vector_env_checks_its_actions():
    v = ShieldVectorEnv(PAPER, num_envs=3, masked_action="raise")
    with pytest.raises(RuntimeError, match="before reset"):
        v.step(np.zeros(3, dtype=np.int64))
    obs, info = v.reset(seed=1)
    with pytest.raises(ValueError, match="expected 3 actions"):
        v.step(np.zeros(2, dtype=np.int64))
    bad = np.zeros(3, dtype=np.int64)
    bad[1] = int(info["action_mask"][1].sum())  # the first masked index
    assert bad[1] < v.single_action_space.n
    with pytest.raises(ValueError, match="masked"):
        v.step(bad)
    bad[1] = 99
    with pytest.raises(IndexError):
        v.step(bad)
    assert obs.shape == v.observation_space.shape
