"""The exceptions of ppc.

Each carries, as its text, the message the ``ppc`` CLI prints (after ``error: ``), and the
structured parts as attributes. They are plain Python classes, so that they pickle (a Dask
worker's error reaches the driver whole).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence

__all__ = [
    "PpcError",
    "Problem",
    "ScenarioError",
    "SweepError",
    "ModelError",
    "ConfigProblem",
    "ConfigError",
    "OutputDirError",
    "MarginError",
]


class PpcError(Exception):
    """Base class of every ppc exception."""


@dataclass(frozen=True)
class Problem:
    """One problem with one key of a scenario, as the CLI lists it.

    ``key`` is the dotted key path (``controller.k_position[2]``: 1-based joint in
    brackets), ``value`` the offending value as written (may be empty), ``message`` what is
    wrong, ``fix`` how to fix it (or ``None``), ``location`` where the key is set (``"line
    3"`` of the file, ``"set by --set"`` for a ``set=`` override, ``None`` for a dict).
    """

    key: str
    value: str
    message: str
    fix: Optional[str] = None
    location: Optional[str] = None

    def __str__(self) -> str:
        head = self.key if not self.value else f"{self.key} = {self.value}"
        if self.location:
            head += f" ({self.location})"
        text = f"{head}: {self.message}"
        if self.fix:
            text += f"\n    fix: {self.fix}"
        return text


class ScenarioError(PpcError, ValueError):
    """A scenario that cannot be run: the CLI's exit code 2.

    ``kind`` is ``"read"`` (the file cannot be read), ``"syntax"`` (not TOML: ``line`` and
    ``column``), ``"override"`` (a malformed ``set=`` entry: ``arg``) or ``"invalid"`` (keys
    with unusable values: ``problems``, a list of :class:`Problem`). ``file`` names the
    scenario (``"<dict>"`` for a dict).
    """

    def __init__(
        self,
        message: str,
        *,
        kind: str = "invalid",
        file: Optional[str] = None,
        problems: Sequence[Problem] = (),
        line: Optional[int] = None,
        column: Optional[int] = None,
        arg: Optional[str] = None,
    ) -> None:
        super().__init__(message)
        self.kind = kind
        self.file = file
        self.problems = list(problems)
        self.line = line
        self.column = column
        self.arg = arg


class SweepError(PpcError, ValueError):
    """A sweep that cannot start (the CLI's exit code 2): ``kind`` (``"read"``,
    ``"syntax"``, ``"invalid"``, ``"base"``, ``"axis"``, ``"too_many_runs"``, ``"runs"``,
    ``"out_dir"``), ``file`` the sweep file, ``key`` the key or axis key at fault (if any)."""

    def __init__(
        self,
        message: str,
        *,
        kind: str = "invalid",
        file: Optional[str] = None,
        key: Optional[str] = None,
    ) -> None:
        super().__init__(message)
        self.kind = kind
        self.file = file
        self.key = key


class ModelError(PpcError, ValueError):
    """A robot model that cannot be built: an unknown name, a URDF that does not load
    (``path``), a bad parameter. The text is the dynamics crate's reason and fix."""

    def __init__(self, message: str, *, path: Optional[str] = None) -> None:
        super().__init__(message)
        self.path = path


@dataclass(frozen=True)
class ConfigProblem:
    """One parameter of a component that cannot be used: ``path`` (a stable field path,
    e.g. ``"k_position"``, ``"position_funnel.end"``), ``joint`` (0-based, or ``None``),
    ``value`` (or the length given), ``message`` (what it must satisfy) and ``fix``."""

    path: str
    joint: Optional[int]
    value: float
    message: str
    fix: str

    def __str__(self) -> str:
        joint = "" if self.joint is None else f"[joint {self.joint + 1}]"
        return f"{self.path}{joint} = {self.value}: {self.message} ({self.fix})"


class ConfigError(PpcError, ValueError):
    """Component parameters that do not configure (``Controller.ppc``,
    ``Observer.super_twisting``, ...): every problem at once, in ``problems``."""

    def __init__(self, message: str, *, problems: Sequence[ConfigProblem] = ()) -> None:
        super().__init__(message)
        self.problems = list(problems)


class OutputDirError(PpcError, ValueError):
    """An output directory the policy of every ppc command refuses (a directory holding
    other files, without ``force``; the current directory; no room), named with a fix."""


class MarginError(PpcError, ValueError):
    """A margin search that cannot start (the CLI's exit code 2): a key of ``over`` the
    scenario does not use, a bad ``lo``/``hi``/``tol``, a scenario that fails at ``lo``."""
