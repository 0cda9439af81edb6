"""Gymnasium environments over the engine: the agent takes the learned layer's seat.

``ShieldEnv`` is a :class:`gymnasium.Env`. Each step is one decision of the learned layer
that has a real choice (two or more admissible candidates); forced moves are executed in
between, and their reward and cost go to the step that preceded them. The GPT tiers propose
and the hard layer filters first, so every candidate is admissible and whatever the agent
picks, the hard layer's safety guarantee holds.

Observation
    ``Box(-inf, inf, (max_candidates, 27), float64)``: one feature row per candidate (the
    learned layer's features, column 12 is the GPT's proposal flag), zero rows after the
    last candidate. ``info["action_mask"]`` (``int8``, 1 for a real candidate) says which
    rows are real; ``env.action_masks()`` returns the same (the sb3-contrib convention).
Action
    ``Discrete(max_candidates)``: the index of a candidate. A masked index is replaced by
    default (``masked_action="replace"``): the GPT's proposal runs when it survived the hard
    layer, else candidate 0, and ``info["masked_action_replaced"]`` is True, with the pick
    in ``info["masked_action"]`` and what ran in ``info["replaced_by"]``; the step's reward
    is lowered by ``masked_penalty`` (default 0). So Gymnasium's ``check_env`` and learners
    that do not mask can step it. With ``masked_action="raise"`` a masked index raises
    ``ValueError``. An index outside the space raises ``IndexError``; stepping after the
    episode terminated raises ``RuntimeError``.
Reward and cost
    The learned layer's: ``+delivery`` per package flown to a waiting customer, ``-per_km``
    per kilometre, ``-per_battery`` per battery of energy, ``-idle`` per hover step, for the
    picked candidate and every forced move until the next decision. ``info["costs"]`` holds
    the four soft cost channels over the same span, ``info["cost"]`` their sum. The sum of
    the step rewards (plus ``info["reward"]`` of ``reset``) is the report's
    ``policy_stats.learned.episode_return`` (less the penalties of replaced picks).

See ``docs/python.md`` for the conventions and ``SafetyShieldEnv`` for the
Safety-Gymnasium step signature.
"""

from __future__ import annotations

import operator
import os
from typing import Any, Optional

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from . import _native
from ._native import Scenario

__all__ = ["ShieldEnv", "SafetyShieldEnv", "ShieldVectorEnv", "Choice"]


class Choice(int):
    """A candidate index that carries how the built-in agent picked it.

    ``BuiltinAgent.act`` returns one; ``ShieldEnv.step`` then counts the agent's critic
    overrides exactly as ``safegpt run`` does. Any other int is the agent's own pick.
    """

    picked: str
    actor_qc: float
    actor_immediate: float
    by_future_cost: bool

    def __new__(cls, index: int, picked: str, actor_qc: float, actor_immediate: float,
                by_future_cost: bool) -> "Choice":
        c = super().__new__(cls, index)
        c.picked = picked
        c.actor_qc = actor_qc
        c.actor_immediate = actor_immediate
        c.by_future_cost = by_future_cost
        return c

    def attribution(self) -> tuple:
        return (self.picked, self.actor_qc, self.actor_immediate, self.by_future_cost)


def _path(p: Any) -> Optional[str]:
    """``p`` (``str`` or ``os.PathLike``) as a ``str``; ``None`` stays ``None``."""
    return None if p is None else os.fspath(p)


def _scenario(scenario: Any, set: Optional[dict]) -> Scenario:
    if scenario is None:
        if set:
            raise ValueError("`set` applies when loading a file: pass the scenario's path")
        return Scenario.paper()
    if isinstance(scenario, Scenario):
        if set:
            raise ValueError("`set` applies when loading: pass a path, or load with set=")
        return scenario
    return Scenario.load(scenario, set=set)


class ShieldEnv(gym.Env):
    """The learned layer's seat in an episode of ``scenario`` (see the module docs).

    Args:
        scenario: a ``.scn`` path (``str`` or ``os.PathLike``), a loaded
            :class:`safegpt.Scenario`, or ``None`` for the engine's built-in paper scenario
            (the one ``scenarios/paper.scn`` describes).
        policy: ``"safegpt"`` (GPT tiers, hard layer, then the agent; the default) or
            ``"rl_only"`` (no GPT: the agent alone among the admissible candidates). Keys of
            the scenario's own policy that this one does not take are left out with a
            :class:`safegpt.ParamWarning`.
        cassette: a recorded cassette the GPT tiers replay; without one they are the
            synthetic stand-in, whose rates the scenario sets.
        config: a ``safegpt.toml`` with the LLM settings the cassette was recorded with
            (templates, tier settings), e.g. ``configs/smollm2.toml``.
        set: scenario overrides, as ``Scenario.load``'s.
        masked_action: ``"replace"`` (default: a masked pick runs the GPT's proposal, else
            candidate 0, flagged in ``info``) or ``"raise"`` (``ValueError``).
        masked_penalty: subtracted from the reward of a step whose pick was replaced
            (default 0; only with ``"replace"``).
        on_cassette_miss: ``"strict"`` (the default, unless ``config`` says otherwise: a
            request the cassette holds no reply for ends the episode with ``EpisodeError``)
            or ``"stand_in"`` (the synthetic stand-in answers it; counted in the report's
            ``policy_stats.backend_stats.stand_in_answers`` and marked ``"stand_in": true``
            in the decision's trace note).
        stand_in: a profile (a ``safegpt.toml``) whose ``[llm.synthetic]`` and
            ``[llm.style]`` the stand-in uses, e.g. ``configs/smollm2_profile.toml`` (the
            stand-in fitted to SmolLM2); default: those of ``config``.
    """

    metadata = {"render_modes": []}

    def __init__(self, scenario: Any = None, policy: str = "safegpt",
                 cassette: Optional[str] = None, config: Optional[str] = None,
                 set: Optional[dict] = None, masked_action: str = "replace",
                 masked_penalty: float = 0.0, on_cassette_miss: Optional[str] = None,
                 stand_in: Optional[str] = None) -> None:
        super().__init__()
        self.scenario = _scenario(scenario, set)
        self.masked_penalty = float(masked_penalty)
        self._session = _native.ShieldSession(self.scenario, policy, _path(cassette),
                                              _path(config), masked_action, True,
                                              on_cassette_miss, _path(stand_in))
        n = self._session.max_candidates
        self.max_candidates = n
        self.cost_names = tuple(self._session.cost_names)
        self.observation_space = spaces.Box(-np.inf, np.inf, (n, self._session.features),
                                            np.float64)
        self.action_space = spaces.Discrete(n)
        self._mask = np.zeros(n, dtype=np.int8)
        self._obs: Optional[np.ndarray] = None
        self._terminated = False

    @property
    def policy(self) -> str:
        return self._session.policy

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        """Starts an episode. ``seed`` is the scenario's root seed (the one ``safegpt run
        --seed`` takes); without one, the next seed is drawn from ``self.np_random``."""
        super().reset(seed=seed)
        episode_seed = seed if seed is not None else int(self.np_random.integers(0, 2**63))
        obs, mask, info = self._session.reset(episode_seed)
        info["seed"] = episode_seed
        self._obs, self._mask, self._terminated = obs, mask, False
        return obs, info

    def step(self, action):
        index = operator.index(action)
        attribution = action.attribution() if isinstance(action, Choice) else None
        obs, mask, reward, terminated, info = self._session.step(index, attribution)
        if info["masked_action_replaced"]:
            reward -= self.masked_penalty
        self._obs, self._mask, self._terminated = obs, mask, terminated
        return obs, reward, terminated, False, info

    def action_masks(self) -> np.ndarray:
        """The current decision's mask as booleans (sb3-contrib's ``MaskablePPO`` reads it)."""
        return self._mask.astype(bool)

    def candidate_actions(self, names: bool = True) -> list:
        """The pending decision's candidates as the engine names its actions
        (``move_to_customer(12)``, ``return_to_base()``, ``idle()``), a sector by its name
        (``go_to_sector(east)``), or with ``names=False`` by its index (``go_to_sector(1)``),
        the candidate's position in the list being the action index either way."""
        return self._session.candidate_actions(names)

    def report(self) -> dict:
        """The episode's report, as ``safegpt run`` writes it, once it terminated."""
        return self._session.report()


class SafetyShieldEnv(ShieldEnv):
    """``ShieldEnv`` with Safety-Gymnasium's step: ``(obs, reward, cost, terminated,
    truncated, info)``, ``cost`` being ``info["cost"]`` (the sum of the soft cost channels).
    OmniSafe's Safety-Gymnasium adapters expect this signature."""

    def step(self, action):
        obs, reward, terminated, truncated, info = super().step(action)
        return obs, reward, info["cost"], terminated, truncated, info


class ShieldVectorEnv(gym.vector.VectorEnv):
    """``num_envs`` ``ShieldEnv`` episodes stepped together in Rust (a rayon pool), with
    batched numpy observations.

    ``reset(seed=s)`` starts episode ``i`` with seed ``s + i``; an episode that terminates
    starts its next one in the same step (``AutoresetMode.SAME_STEP``), with seed
    ``s + i + k * num_envs`` for its k-th episode, so ``obs[i]`` is the new episode's first
    decision, ``info["reports"]`` lists ``(i, report)`` of the finished ones and
    ``info["reset_reward"]`` holds the new episode's reward before its first decision (as
    ``ShieldEnv.reset``'s ``info["reward"]``; 0 on the shipped scenarios). Actions are
    candidate indices, checked against ``info["action_mask"]`` as ``ShieldEnv`` checks them
    (a masked one is replaced by default; ``info["replaced"]`` says which).
    Results do not depend on ``workers``.
    """

    metadata = {"render_modes": [], "autoreset_mode": gym.vector.AutoresetMode.SAME_STEP}

    def __init__(self, scenario: Any = None, num_envs: int = 8, policy: str = "safegpt",
                 cassette: Optional[str] = None, config: Optional[str] = None,
                 set: Optional[dict] = None, masked_action: str = "replace",
                 workers: Optional[int] = None, masked_penalty: float = 0.0,
                 on_cassette_miss: Optional[str] = None,
                 stand_in: Optional[str] = None) -> None:
        self.scenario = _scenario(scenario, set)
        self.masked_penalty = float(masked_penalty)
        self._session = _native.VectorSession(self.scenario, num_envs, policy, _path(cassette),
                                              _path(config), masked_action, workers,
                                              on_cassette_miss, _path(stand_in))
        self.num_envs = num_envs
        n = self._session.max_candidates
        self.single_observation_space = spaces.Box(-np.inf, np.inf, (n, self._session.features),
                                                   np.float64)
        self.single_action_space = spaces.Discrete(n)
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space,
                                                              num_envs)
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, num_envs)
        self._mask = np.zeros((num_envs, n), dtype=np.int8)

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        """Starts episode ``i`` with seed ``seed + i``; without a seed the base is drawn from
        a generator seeded by the last seeded reset."""
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        elif not hasattr(self, "_rng"):
            self._rng = np.random.default_rng()
        base = seed if seed is not None else int(self._rng.integers(0, 2**62))
        self._np_random_seed = base
        obs, mask = self._session.reset(base)
        self._mask = mask
        return obs, {"action_mask": mask, "seed": base}

    def step(self, actions):
        a = np.asarray(actions, dtype=np.int64)
        obs, mask, reward, cost, costs, terminated, extra = self._session.step(a)
        if self.masked_penalty:
            reward = reward - self.masked_penalty * extra["replaced"]
        self._mask = mask
        info = {"action_mask": mask, "cost": cost, "costs": costs,
                "replaced": extra["replaced"], "reset_reward": extra["reset_reward"],
                "reports": extra["reports"]}
        return obs, reward, terminated, np.zeros(self.num_envs, dtype=bool), info

    def action_masks(self) -> np.ndarray:
        return self._mask.astype(bool)


def _register() -> None:
    ids = gym.registry
    if "safegpt/Shield-v0" not in ids:
        gym.register(id="safegpt/Shield-v0", entry_point="safegpt.envs:ShieldEnv")
    if "safegpt/SafetyShield-v0" not in ids:
        gym.register(id="safegpt/SafetyShield-v0", entry_point="safegpt.envs:SafetyShieldEnv")


_register()
