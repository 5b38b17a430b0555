"""ppc from Python: prescribed performance control of robot manipulators over delayed links.

The reference implementation of the delay-compensating PPC and super-twisting disturbance
observer of Wang, Shen, Li and Zhang (Electronics 2025, 14, 4218). Every object here wraps
the same Rust components and simulator as the ``ppc`` CLI:

- :func:`run`, :func:`check`: a scenario (a path, a dict in the scenario format, or the
  paper's Delay-1 scenario) validated and simulated, its ``metrics.json`` and trajectory;
- :class:`Simulator`: the closed loop, tick by tick;
- :class:`Controller`, :class:`Observer`: the real-time components, for a loop around a
  plant of your own; :class:`Status` the outcome of an update, :class:`Code` its codes;
- :class:`Model`: a robot's ``M``, ``C``, ``G`` and forward dynamics;
- :func:`sweep`: a sweep file on a Dask cluster (or in this process), with the same
  ``results.csv`` as ``ppc sweep``;
- :func:`margin`: the largest value of a key for which the run keeps its funnel, as
  ``ppc margin``;
- ``controller=``: your own control law, a Python object with ``update(t, stamp, q, qd)``
  (:func:`run`, :class:`Simulator`) or a factory of them (:func:`sweep`, :func:`margin`), run
  by the same controller component, delays, certificate and outputs as a built-in law.

Errors are exceptions (:class:`ScenarioError`, :class:`SweepError`, :class:`ModelError`,
:class:`ConfigError`, :class:`OutputDirError`) with the CLI's messages.
"""

from __future__ import annotations

import enum
import json
import os
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Sequence, Union

import numpy as np

from ._errors import (
    ConfigError,
    ConfigProblem,
    MarginError,
    ModelError,
    OutputDirError,
    PpcError,
    Problem,
    ScenarioError,
    SweepError,
)
from . import _ppc
from ._ppc import Controller, Model, Observer, Simulator, Status, column_names
from ._sweep import SweepResult, sweep

__version__: str = _ppc.VERSION

#: A scenario: ``None`` (the paper's Delay 1), a path to a TOML file, or a dict in the
#: scenario format (``{"sim": {"t_end": 2.0}, "controller": {"k_position": [2, 0.25]}}``).
Scenario = Union[None, str, "os.PathLike[str]", Mapping[str, Any]]
#: Overrides, as ``--set``: ``{"sim.t_end": 2.0}`` or ``["sim.t_end=2"]``.
Overrides = Union[None, Mapping[str, Any], Sequence[str]]

__all__ = [
    "run",
    "check",
    "check_toml",
    "RunResult",
    "Simulator",
    "Controller",
    "Observer",
    "Status",
    "Code",
    "Model",
    "sweep",
    "SweepResult",
    "margin",
    "MarginError",
    "column_names",
    "BUILTIN_ROBOTS",
    "PpcError",
    "Problem",
    "ScenarioError",
    "SweepError",
    "ModelError",
    "ConfigProblem",
    "ConfigError",
    "OutputDirError",
    "Scenario",
    "Overrides",
]

#: Names accepted by :class:`Model` and ``robot.kind``.
BUILTIN_ROBOTS: List[str] = list(_ppc.BUILTIN_ROBOTS)


class Code(enum.IntEnum):
    """The stable status codes of :attr:`Status.code` (``ppc_control::status::code``).

    ``value`` of a :class:`Status` per code: ``CLAMPED``/``FUNNEL_LEFT`` the normalised
    error; ``NON_FINITE_MEASUREMENT`` the value of ``q`` or ``qd``; ``NON_FINITE_TIME`` the
    time; ``STAMP_BACKWARDS`` ``stamp - previous stamp``; ``STAMP_IN_FUTURE`` ``stamp - t``;
    ``STAMP_TOO_OLD`` ``tau_s``; ``TIME_NOT_INCREASING`` ``t - previous t``;
    ``WRONG_LENGTH`` the length; ``HISTORY`` the time asked of the output history;
    ``NON_FINITE_TORQUE`` the torque; ``PERIOD_MISMATCH`` ``t - t_last``;
    ``NON_FINITE_COMMAND`` the user law's NaN or infinite output; ``LAW_FAILED`` the user
    law's own error code.
    """

    OK = 0
    CLAMPED = 1
    FUNNEL_LEFT = 2
    NON_FINITE_MEASUREMENT = 3
    NON_FINITE_TIME = 4
    STAMP_BACKWARDS = 5
    STAMP_IN_FUTURE = 6
    STAMP_TOO_OLD = 7
    TIME_NOT_INCREASING = 8
    WRONG_LENGTH = 9
    NOT_ACTIVE = 10
    HISTORY = 11
    NON_FINITE_RESULT = 12
    NON_FINITE_TORQUE = 13
    PERIOD_MISMATCH = 14
    NON_FINITE_COMMAND = 15
    LAW_FAILED = 16


class RunResult:
    """The result of :func:`run`.

    Attributes:
        metrics: ``metrics.json`` as a dict (``status``, ``t_end``, ``t_stop``, ``steps``,
            ``violation``, ``clamped``, ``message``, ``summary``, ``joints``: one dict per
            joint, over the whole run; ``until_violation``: ``None``, or the same metrics up
            to the run's first violation with its ``t``, ``by``, ``joint``, ``stage``,
            ``ticks``).
        trajectory: ``trajectory.csv`` as a dict of float64 arrays, keyed by its column
            names (:func:`column_names`), in column order.
        columns: the column names.
        scenario: the resolved scenario (a dict: every default filled in).
        out: the directory the run was published to (``out=``), else ``None``.
        notes: what publishing repaired or moved aside, one sentence each.
    """

    def __init__(
        self,
        metrics: Dict[str, Any],
        trajectory: Dict[str, np.ndarray],
        scenario: Dict[str, Any],
        out: Optional[Path] = None,
        notes: Sequence[str] = (),
    ) -> None:
        self.metrics = metrics
        self.trajectory = trajectory
        self.columns: List[str] = list(trajectory)
        self.scenario = scenario
        self.out = out
        self.notes = list(notes)

    @property
    def status(self) -> str:
        """``"completed"``, ``"funnel_violated"`` or ``"diverged"``."""
        return str(self.metrics["status"])

    @property
    def summary(self) -> str:
        """How the run ended and which ticks each set of metrics covers, as ``ppc run``
        prints it (``"diverged at t = 0.6474 s; metrics up to the violation at t = 0.6312 s
        (...)"``): a run that left its funnel or diverged has its metrics up to the first
        violation in ``metrics["until_violation"]``, the whole run's in ``metrics["joints"]``.
        """
        return str(self.metrics["summary"])

    def to_pandas(self) -> "Any":
        """The trajectory as a ``pandas.DataFrame`` (columns in ``trajectory.csv``'s order).

        Raises ``ImportError`` with the install command when pandas is not installed.
        """
        try:
            import pandas as pd  # type: ignore[import-untyped,unused-ignore]
        except ImportError as e:  # pragma: no cover - exercised with pandas hidden
            raise ImportError(
                "RunResult.to_pandas() needs pandas, which is not installed: "
                "pip install pandas (the trajectory is in RunResult.trajectory as numpy "
                "arrays without it)"
            ) from e
        return pd.DataFrame(self.trajectory, columns=self.columns)

    def __repr__(self) -> str:
        rows = len(next(iter(self.trajectory.values()))) if self.trajectory else 0
        return (
            f"RunResult(scenario={self.metrics.get('scenario')!r}, status={self.status!r}, "
            f"rows={rows}, out={str(self.out) if self.out else None!r}, "
            f"summary={self.metrics.get('summary')!r})"
        )


def run(
    scenario: Scenario = None,
    set: Overrides = None,
    *,
    out: Union[None, str, "os.PathLike[str]"] = None,
    force: bool = False,
    controller: Any = None,
    plots: bool = False,
) -> RunResult:
    """Validates and simulates a scenario, as ``ppc run`` does.

    Args:
        scenario: ``None`` (the paper's Delay-1 scenario), a path to a scenario file, or a
            dict in the scenario format (turned into TOML text and validated exactly as a
            file: the same errors).
        set: overrides on top of it, as ``--set``: ``{"sim.t_end": 2.0}`` or
            ``["sim.t_end=2"]``.
        out: also publish ``trajectory.csv``, ``metrics.json`` and ``scenario.toml`` (and
            the plots with ``plots=True``) into this directory, as ``ppc run`` does (staged,
            published whole).
        force: replace an output directory that holds other files (moved aside to
            ``<dir>.replaced-N``), as ``--force``.
        controller: your own control law in place of the scenario's: an object with
            ``update(t, stamp, q, qd)`` returning one torque per joint, called at every
            control instant with the delayed measurement ``q(stamp)``, ``qd(stamp)`` (numpy
            arrays reused between calls: copy them to keep them); optionally ``reset()``
            (called when the run starts), ``name`` (a ``str``) and ``reference`` (``"t"`` or
            ``"stamp"``: ``update(t, stamp, q, qd, q_ref, qd_ref, qdd_ref)`` with the
            reference at that time). An exception ends the run with status
            ``controller_failed`` and its traceback in ``metrics["message"]``; a return
            value that is not one real number per joint, or a NaN or infinite one, too.
        plots: with ``out``, draw the plots too (PNG and SVG), as ``ppc run``.

    Returns:
        a :class:`RunResult`.

    Raises:
        ScenarioError: the scenario does not validate (the CLI's message; ``problems``).
        OutputDirError: ``out`` is refused by the policy.
        KeyboardInterrupt: Ctrl-C, or raised in the controller's code (the run stops within
            4096 ticks; nothing is published).
        TypeError: ``controller`` has no method ``update``.
        ConfigError: the controller cannot be used (its ``reference`` is not ``None``,
            ``"t"`` or ``"stamp"``).

    The simulation runs without the GIL: other Python threads run meanwhile (a Python
    controller takes the GIL for each of its calls).
    """
    raw = _ppc.run(
        scenario, set, None if out is None else os.fspath(out), force, controller, plots
    )
    data = raw["data"]
    trajectory = {name: data[j] for j, name in enumerate(raw["columns"])}
    return RunResult(
        metrics=json.loads(raw["metrics_json"]),
        trajectory=trajectory,
        scenario=raw["scenario"],
        out=None if raw["out"] is None else Path(raw["out"]),
        notes=raw["notes"],
    )


def check(scenario: Scenario = None, set: Overrides = None) -> Dict[str, Any]:
    """Validates a scenario and returns it resolved (a dict, every default filled in), as
    ``ppc check`` prints it. ``run(check(s))`` is the run of ``s``.

    Raises:
        ScenarioError: the scenario does not validate.
    """
    result: Dict[str, Any] = _ppc.check(scenario, set)
    return result


def check_toml(scenario: Scenario = None, set: Overrides = None) -> str:
    """The resolved scenario as TOML text (what ``ppc run`` writes to ``scenario.toml``)."""
    text: str = _ppc.check_toml(scenario, set)
    return text


def margin(
    scenario: Scenario,
    over: str,
    set: Overrides = None,
    *,
    lo: Optional[float] = None,
    hi: Optional[float] = None,
    tol: Union[None, str, float] = None,
    controller: Any = None,
    out: Union[None, str, "os.PathLike[str]"] = None,
    force: bool = False,
    jobs: int = 0,
) -> Dict[str, Any]:
    """The largest value of a scenario key (or of several, ``"a,b"``, set to the same value)
    for which the run keeps its funnel, by the deterministic bisection of ``ppc margin``.

    Args:
        scenario: as :func:`run`.
        over: ``KEY[,KEY...]`` (``"delay.state.delay"``; ``KEY*factor`` as ``--over``).
        set: overrides, as :func:`run`.
        lo, hi, tol: as ``--lo``, ``--hi``, ``--tol`` (``tol``: a number in the key's unit or
            a percentage such as ``"1%"``); defaults as ``ppc margin``.
        controller: a factory (a callable, e.g. your controller's class) returning a fresh
            controller object (as :func:`run`'s ``controller``) for each run of the search.
            It is called from the search's worker threads, each call and each ``update``
            with the GIL: see the README on parallelism.
        out: also publish ``margin.json`` and the search's plot there, as ``ppc margin``.
        force: replace an output directory that holds other files, as ``--force``.
        jobs: threads (0: one per core).

    Returns:
        ``margin.json`` as a dict (``margin``, ``first_failing``, ``summary``, ``points``, ...);
        with ``out``, its key ``"out"`` is the published directory.

    Raises:
        MarginError: the search cannot start (a key the scenario does not use, bad bounds).
        KeyboardInterrupt: Ctrl-C, or raised in a controller; nothing is written.
    """
    text, published = _ppc.margin(
        scenario,
        over,
        set,
        lo,
        hi,
        None if tol is None else str(tol),
        controller,
        None if out is None else os.fspath(out),
        force,
        jobs,
    )
    report: Dict[str, Any] = json.loads(text)
    if published is not None:
        report["out"] = Path(published)
    return report
