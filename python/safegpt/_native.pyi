"""Type stubs of the native module ``safegpt._native``."""

from os import PathLike
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

_Path = Union[str, "PathLike[str]"]

__version__: str

class ScenarioError(Exception):
    """A scenario that does not load; ``str(e)`` is the rendered diagnostics."""

    file: Optional[str]
    """The file of the first error, as shown to the user."""
    line: int
    """1-based line of the first error (0 without a position)."""
    column: int
    """1-based column of the first error, in characters (0 without a position)."""
    message: str
    """What is wrong, for the first error."""
    problems: List[Dict[str, Any]]
    """Every problem: code, severity, message, file, line, column, help."""

class EpisodeError(Exception):
    """An episode that could not be run."""

class ParamWarning(UserWarning):
    """Policy parameters left out because the policy was switched: each belongs to the
    policy the scenario names and not to the one flown."""

class Scenario:
    """A scenario loaded from a ``.scn`` file and checked as ``safegpt check`` checks it."""

    @staticmethod
    def load(
        path: Union[str, "PathLike[str]"], set: Optional[Mapping[str, Any]] = None
    ) -> "Scenario":
        """Loads ``path``; ``set`` holds ``--set`` overrides (``{"fleet.size": 5}``).

        Raises ``ScenarioError`` with the file, line and column of what is wrong.
        """
    @property
    def name(self) -> str: ...
    @property
    def seed(self) -> int:
        """The root seed of every RNG stream."""
    @seed.setter
    def seed(self, value: int) -> None: ...
    @property
    def policy(self) -> str:
        """The policy that flies it; setting an unknown name raises ``ValueError``."""
    @policy.setter
    def policy(self, value: str) -> None: ...
    @property
    def source_hash(self) -> str:
        """SHA-256 (hex) over every file read to load it."""
    def to_json(self) -> str:
        """The lowered scenario (SI units) as JSON text."""
    @staticmethod
    def paper() -> "Scenario":
        """The engine's built-in paper scenario (what ``safegpt run`` flies without a file)."""

def run(
    scenario: Union[Scenario, _Path],
    policy: Optional[str] = None,
    seed: Optional[int] = None,
    cassette: Optional[_Path] = None,
    config: Optional[_Path] = None,
    on_cassette_miss: Optional[str] = None,
    stand_in: Optional[_Path] = None,
) -> Dict[str, Any]:
    """One offline episode; its report as a dict (``safegpt run``'s ``report.json``).

    ``scenario`` is a loaded ``Scenario`` or a ``.scn`` path. ``cassette`` is replayed by the
    GPT tiers (never the network), strictly unless ``on_cassette_miss="stand_in"`` (the
    synthetic stand-in, with the profile ``stand_in``, answers what it lacks); ``config`` is
    a ``safegpt.toml`` with the LLM settings it was recorded with. Raises ``EpisodeError``
    when the episode cannot be run.
    """

def compare_json(
    scenario: Union[Scenario, _Path],
    policies: Sequence[str],
    seeds: Sequence[int],
    episodes: int = 1,
    checkpoints: Optional[Mapping[str, _Path]] = None,
    cassette: Optional[_Path] = None,
    config: Optional[_Path] = None,
    jobs: Optional[int] = None,
) -> str:
    """``safegpt compare`` as JSON rows (use ``safegpt.compare``)."""

def sweep_json(
    path: _Path,
    out: _Path,
    set: Optional[Mapping[str, Any]] = None,
    axes: Optional[Sequence[str]] = None,
    resume: bool = False,
    cassette: Optional[_Path] = None,
    config: Optional[_Path] = None,
    jobs: Optional[int] = None,
) -> str:
    """``safegpt sweep`` as JSON rows (use ``safegpt.sweep``)."""

class ShieldSession:
    """The native half of ``safegpt.envs.ShieldEnv``: one learned-layer seat."""

    def __init__(
        self,
        scenario: Union[Scenario, _Path],
        policy: Optional[str] = None,
        cassette: Optional[_Path] = None,
        config: Optional[_Path] = None,
        masked_action: str = "replace",
        hard_layer: bool = True,
        on_cassette_miss: Optional[str] = None,
        stand_in: Optional[_Path] = None,
    ) -> None: ...
    max_candidates: int
    features: int
    cost_names: List[str]
    policy: str
    hard_layer: bool
    drones: int
    def reset(
        self, seed: int
    ) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.int8], Dict[str, Any]]:
        """Starts an episode: the first decision's ``(obs, mask, info)``."""
    def step(
        self, action: int, attribution: Optional[Tuple[str, float, float, bool]] = None
    ) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.int8], float, bool, Dict[str, Any]]:
        """Executes a candidate: ``(obs, mask, reward, terminated, info)``."""
    def report(self) -> Dict[str, Any]:
        """The finished episode's report."""
    def candidate_actions(self, names: bool = True) -> List[str]: ...
    def candidate_features(self) -> npt.NDArray[np.float64]: ...
    def bench_rust_loop(self, seeds: Sequence[int]) -> Tuple[int, float]:
        """Episodes in Rust alone, candidate 0 at every decision: ``(decisions, seconds)``."""

class VectorSession:
    """The native half of ``safegpt.envs.ShieldVectorEnv``."""

    def __init__(
        self,
        scenario: Union[Scenario, _Path],
        num_envs: int,
        policy: Optional[str] = None,
        cassette: Optional[_Path] = None,
        config: Optional[_Path] = None,
        masked_action: str = "replace",
        workers: Optional[int] = None,
        on_cassette_miss: Optional[str] = None,
        stand_in: Optional[_Path] = None,
    ) -> None: ...
    num_envs: int
    max_candidates: int
    features: int
    workers: int
    def reset(self, seed: int) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.int8]]: ...
    def step(self, actions: npt.NDArray[np.int64]) -> Tuple[Any, ...]:
        """``(obs, mask, reward, cost, costs, terminated, {"replaced", "reports"})``."""

class BuiltinAgent:
    """The shipped learned layer's agent (actor, safety critic, ``Q_c > b`` override)."""

    def __init__(self, scenario: Union[Scenario, _Path], policy: Optional[str] = None) -> None: ...
    threshold: float
    def choose(
        self, obs: npt.NDArray[np.float64], n: int
    ) -> Tuple[int, str, float, float, bool]:
        """The pick among the first ``n`` rows: ``(index, picked, actor_qc,
        actor_immediate, by_future_cost)``."""

def policy_names() -> List[str]:
    """The registered policies, in the order the CLI lists them."""
