"""Type stubs of the native module ``safegpt._native``."""

from os import PathLike
from typing import Any, Dict, List, Mapping, Optional, Union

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

def run(
    scenario: Scenario, policy: Optional[str] = None, seed: Optional[int] = None
) -> Dict[str, Any]:
    """One offline episode; its report as a dict (``safegpt run``'s ``report.json``).

    Raises ``EpisodeError`` when the episode cannot be run.
    """

def policy_names() -> List[str]:
    """The registered policies, in the order the CLI lists them."""
