"""Agents for ``ShieldEnv``: ours, so yours can be set beside it on the same seeds."""

from __future__ import annotations

from typing import Any, Optional

import numpy as np

from . import _native
from .envs import Choice, ShieldEnv, _scenario

__all__ = ["BuiltinAgent", "RandomAgent"]


class BuiltinAgent:
    """The shipped learned layer's agent (actor, safety critic and the ``Q_c > b``
    override) acting on ``ShieldEnv`` observations. Flying it through ``ShieldEnv`` gives
    the report ``safegpt run`` gives with the same scenario, policy and seed.

    Args:
        scenario: what ``ShieldEnv`` takes, or a ``ShieldEnv`` (its scenario and policy).
        policy: ``"safegpt"`` or ``"rl_only"``; the checkpoint is the scenario's, else the
            built-in one for that policy.
    """

    def __init__(self, scenario: Any = None, policy: Optional[str] = None,
                 set: Optional[dict] = None) -> None:
        if isinstance(scenario, ShieldEnv):
            policy = policy or scenario.policy
            scenario = scenario.scenario
        else:
            scenario = _scenario(scenario, set)
        self._agent = _native.BuiltinAgent(scenario, policy or "safegpt")

    @property
    def threshold(self) -> float:
        """The override threshold ``b``."""
        return self._agent.threshold

    def act(self, obs: np.ndarray, info: dict) -> Choice:
        """The agent's pick for the decision ``obs`` (with ``info["action_mask"]``)."""
        n = int(np.count_nonzero(info["action_mask"]))
        return Choice(*self._agent.choose(obs, n))


class RandomAgent:
    """Picks uniformly among the admissible candidates, with its own seeded generator."""

    def __init__(self, seed: Optional[int] = None) -> None:
        self._rng = np.random.default_rng(seed)

    def act(self, obs: np.ndarray, info: dict) -> int:
        return int(self._rng.choice(np.flatnonzero(info["action_mask"])))
