"""SafeGPT from Python: scenarios with the scenario language's diagnostics, and offline episodes.

>>> import safegpt
>>> s = safegpt.Scenario.load("scenarios/paper.scn", set={"fleet.size": 5})
>>> report = safegpt.run(s, policy="planner", seed=3)
>>> report["delivered"]
100

Loading is the CLI's (``safegpt check`` reports the same problems), running is the CLI's
(``safegpt run`` gives the same report), and so are ``compare`` and ``sweep``, whose tables
come back as rows. The environments are in ``safegpt.envs`` (Gymnasium: ``ShieldEnv``,
``SafetyShieldEnv``, ``ShieldVectorEnv``) and ``safegpt.fleet`` (PettingZoo: ``FleetEnv``,
``FleetParallelEnv``); the shipped learned layer as an agent is
``safegpt.agents.BuiltinAgent``. See ``docs/python.md``.

Wherever a scenario is taken, a loaded :class:`Scenario` or the path of a ``.scn`` file
(``str`` or ``os.PathLike``) will do. Switching a scenario's policy (``policy=``,
``Scenario.policy = ...``, ``set={"policy": ...}``) leaves out the parameters of its own
policy that the new one does not take, each with a :class:`ParamWarning`.
"""

from ._native import (
    EpisodeError,
    ParamWarning,
    Scenario,
    ScenarioError,
    __version__,
    policy_names,
    run,
)
from .tables import compare, sweep
from . import envs as _envs  # registers safegpt/Shield-v0 and safegpt/SafetyShield-v0

__all__ = [
    "EpisodeError",
    "ParamWarning",
    "Scenario",
    "ScenarioError",
    "__version__",
    "policy_names",
    "run",
    "compare",
    "sweep",
]
