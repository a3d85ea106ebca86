"""What a scenario declares and what a run of it returns.

A :class:`Scenario` is the one registered object of a scenario module: its setup (the
:class:`ScenarioOption` s with their defaults and ranges, the durations, the demo's runs), its run
(simulation and metrics), its goal (the pass/fail check of one run's metrics), its figures and
its report section. :class:`ScenarioSpec` is what to simulate (a scenario name, the observer's
model and the scenario's own options); :class:`ScenarioResult` a finished run with its
:class:`Goal`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from sysid.errors import InputError
from sysid.runtime.observer import MIN_OBSERVER_GAIN

__all__ = ["MAX_DURATION_S", "PERIOD", "Goal", "Scenario", "ScenarioOption", "ScenarioResult", "ScenarioSpec"]

PERIOD = 0.01  # the paper's 10 ms control loop
# an hour of 100 Hz interaction (360 000 ticks, ~10 min of simulation); 1e9 s ran with no end
MAX_DURATION_S = 3600.0
_KINDS = ("bool", "choice", "float")


@dataclass(frozen=True)
class ScenarioOption:
    """One option of a scenario: its spec field, CLI flag, default and allowed values.

    Attributes:
        name: the spec's key (``target_width``); the CLI flag is ``--target-width``.
        kind: ``bool`` (``--name/--no-name``), ``choice`` (one of ``choices``) or ``float``.
        default: the value when not given.
        help: the CLI help line.
        choices: the allowed values of a ``choice``.
        low, high: the closed range of a ``float``; unit: its unit in messages (``m``).
    """

    name: str
    kind: str
    default: Any
    help: str
    choices: tuple[str, ...] = ()
    low: float = -math.inf
    high: float = math.inf
    unit: str = ""

    def __post_init__(self) -> None:
        if not self.name.isidentifier() or self.name != self.name.lower():
            raise InputError(f"scenario option {self.name!r}: expected a lower-case identifier such as target_width")
        if self.kind not in _KINDS:
            raise InputError(f"scenario option {self.name}: kind must be one of {list(_KINDS)}, got {self.kind!r}")
        if self.kind == "choice" and self.default not in self.choices:
            raise InputError(f"scenario option {self.name}: default {self.default!r} is not among {self.choices}")

    @property
    def flag(self) -> str:
        """``--target-width``."""
        return "--" + self.name.replace("_", "-")

    def check(self, value: Any) -> Any:
        """The value, validated (floats converted).

        Raises:
            InputError: outside the choices or the range, naming the flag.
        """
        if self.kind == "bool":
            if not isinstance(value, bool):
                raise InputError(f"{self.flag} must be true or false, got {value!r}")
            return value
        if self.kind == "choice":
            if value not in self.choices:
                raise InputError(f"{self.flag} must be {' or '.join(self.choices)}, got {value!r}")
            return value
        try:
            number = float(value)
        except (TypeError, ValueError):
            number = math.nan
        if not (self.low <= number <= self.high):
            raise InputError(f"{self.flag} must be {self.low}..{self.high} {self.unit}".rstrip() + f", got {value}")
        return number


@dataclass(frozen=True)
class Goal:
    """The pass/fail check of one run: ``value`` against ``limit`` in the sense ``<=`` or ``>=``.

    Attributes:
        what: what is checked, in words (``worst overshoot past θ_u, θ_l [deg]``).
        value: the run's figure; limit: the bar; sense: ``<=`` or ``>=``.
        why: where the bar comes from (the paper's claim).
    """

    what: str
    value: float
    limit: float
    sense: str
    why: str = ""

    def __post_init__(self) -> None:
        if self.sense not in ("<=", ">="):
            raise InputError(f"goal {self.what!r}: sense must be <= or >=, got {self.sense!r}")

    @property
    def met(self) -> bool:
        """True when the value is finite and on the right side of the limit."""
        if not math.isfinite(self.value):
            return False
        return self.value <= self.limit if self.sense == "<=" else self.value >= self.limit

    def text(self) -> str:
        """``met: worst overshoot 1.2 <= 5`` or ``MISSED: ...``."""
        return f"{'met' if self.met else 'MISSED'}: {self.what} {self.value:.4g} {self.sense} {self.limit:g}"

    def to_dict(self) -> dict[str, Any]:
        """The goal as JSON (``met`` included)."""
        return {"what": self.what, "value": self.value, "limit": self.limit, "sense": self.sense, "met": self.met,
                "why": self.why}


class ScenarioSpec:
    """What to simulate: a registered scenario, the observer's model, and the scenario's options.

    ``ScenarioSpec(name="hug", target_width=0.3)``: options are keywords (or ``options={...}``);
    one the scenario does not declare is refused, the others take the scenario's defaults, and
    ``spec.target_width`` reads them. Immutable; equal when every field is.

    Attributes:
        name: a registered scenario (:func:`sysid.scenarios.scenario_names`).
        robot: registered robot name (None: the registry's demo robot, ``DEMO_ROBOT``).
        model: ``params`` (an identified params.json, the default), ``nominal`` or ``truth``.
        params: path of params.json when model == "params".
        observer_gain: L [1/s] for every joint.
        duration: run time [s]; None for the scenario's own.
        seed: measurement-noise seed; truth_seed: the simulated robot.
        options: the scenario's options, every declared one present.
    """

    __slots__ = ("name", "robot", "model", "params", "observer_gain", "duration", "seed", "truth_seed", "options")

    def __init__(self, name: str, robot: str | None = None, model: str = "params", params: str | None = None,
                 observer_gain: float = 50.0, duration: float | None = None, seed: int = 0,
                 truth_seed: int | None = None, options: Mapping[str, Any] | None = None, **named: Any) -> None:
        from sysid.model.registry import DEMO_ROBOT
        from sysid.scenarios.registry import get_scenario

        robot = DEMO_ROBOT if robot is None else robot
        scenario = get_scenario(name)
        given = {**(options or {}), **named}
        declared = {o.name: o for o in scenario.options}
        extra = [k for k in given if k not in declared]
        if extra:
            takes = ", ".join(o.flag for o in scenario.options) or "no options of its own"
            raise InputError(f"{', '.join('--' + k.replace('_', '-') for k in extra)}: not an option of scenario "
                             f"{name} (it takes {takes}); drop it")
        values = {k: o.check(given.get(k, o.default)) for k, o in declared.items()}
        for key, value in (("name", name), ("robot", robot), ("model", model), ("params", params),
                           ("observer_gain", observer_gain), ("duration", duration), ("seed", seed),
                           ("truth_seed", truth_seed), ("options", values)):
            object.__setattr__(self, key, value)
        self._check(scenario)

    def _check(self, scenario: Scenario) -> None:
        if self.model not in ("params", "nominal", "truth"):
            raise InputError(f"observer model must be params, nominal or truth, got {self.model!r}")
        if self.model == "params" and not self.params:
            raise InputError("the runtime needs identified parameters: give --params params.json "
                             "(or --model nominal / --model truth explicitly)")
        low = scenario.min_duration_s
        if self.duration is not None and not (low <= self.duration <= MAX_DURATION_S):
            raise InputError(f"--duration must be {low:g}..{MAX_DURATION_S:g} s for {self.name} "
                             f"({scenario.min_duration_why}), got {self.duration!r}; omit it for the scenario's "
                             "own length")
        if not (math.isfinite(self.observer_gain) and self.observer_gain >= MIN_OBSERVER_GAIN):
            raise InputError(f"--gain must be a finite observer gain >= {MIN_OBSERVER_GAIN:g} 1/s, got "
                             f"{self.observer_gain!r}; typical: 20-100")

    def __setattr__(self, key: str, value: Any) -> None:
        raise AttributeError(f"ScenarioSpec is immutable; build a new one (cannot set {key})")

    def __getattr__(self, key: str) -> Any:  # only called for names that are not slots: the options
        options = object.__getattribute__(self, "options")
        if key in options:
            return options[key]
        raise AttributeError(f"scenario {object.__getattribute__(self, 'name')} has no option {key!r}")

    def as_dict(self) -> dict[str, Any]:
        """The spec as JSON: name, robot, model, params, the options, observer_gain, duration, seeds."""
        head = {k: getattr(self, k) for k in ("name", "robot", "model", "params")}
        tail = {k: getattr(self, k) for k in ("observer_gain", "duration", "seed", "truth_seed")}
        return {**head, **self.options, **tail}

    def __eq__(self, other: object) -> bool:
        return isinstance(other, ScenarioSpec) and self.as_dict() == other.as_dict()

    def __hash__(self) -> int:
        return hash(tuple(self.as_dict().items()))

    def __repr__(self) -> str:
        return "ScenarioSpec(" + ", ".join(f"{k}={v!r}" for k, v in self.as_dict().items()) + ")"

    def __reduce__(self) -> tuple:  # copy and pickle rebuild through the checks
        return (_spec_from_dict, (self.as_dict(),))


def _spec_from_dict(content: dict[str, Any]) -> ScenarioSpec:
    return ScenarioSpec(**content)


@dataclass(frozen=True)
class ScenarioResult:
    """A finished scenario: its metrics, the log, the robot it ran on and its goal.

    Attributes:
        spec: what ran.
        metrics: the scenario's figures (JSON-able).
        log: the :class:`sysid.runtime.loop.InteractionLog`.
        joints: (n,) joint names of the log's columns.
        warnings: the admittance's damping-ratio checks.
        robot: the :class:`sysid.model.RobotSpec` it ran on (its lock angles), for the clearance.
        goal: the pass/fail check of the metrics; None when this setting has no goal (a
            comparison run such as alpha without α).
    """

    spec: ScenarioSpec
    metrics: dict
    log: Any
    joints: tuple[str, ...]
    warnings: tuple[str, ...] = field(default=())
    robot: Any = field(default=None, repr=False)
    goal: Goal | None = None

    @property
    def goal_met(self) -> bool | None:
        """True/False when the run has a goal, None when it has none."""
        return None if self.goal is None else self.goal.met


def _name_of(spec: Mapping[str, Any]) -> str:
    return str(spec.get("name"))


@dataclass(frozen=True)
class Scenario:
    """One registered scenario: setup, run, metrics with their goal, figures and report section.

    Attributes:
        name: the CLI's NAME and the spec's ``name`` (``alpha``).
        title: the report section's heading; summary: one line for ``sysid scenario --help``.
        run: spec → :class:`ScenarioResult` (metrics computed, goal not yet set).
        goal: (spec, metrics) → :class:`Goal`, or None when the setting has no goal.
        options: the scenario's own options (CLI flags, defaults, ranges).
        default_duration_s: its own length [s]; quick_duration_s: the quick demo's [s].
        min_duration_s: the shortest accepted ``--duration`` [s], and min_duration_why the reason.
        demo_runs: the option settings the demo runs, one file each (``scenario_<key>.mcap``).
        key: spec dict → the run's comparison key (``alpha_on``); None: the name and the option values.
        figure_ids: the figures its section draws from the demo's runs, in page order.
        section: (report context, key → :class:`sysid.report.ScenarioRun` of this scenario) →
            :class:`sysid.render.html.Section`; None: a table of the metrics and one figure per run.
        environment: spec → (environment shapes, names of intended contacts) for the clearance check.
    """

    name: str
    title: str
    summary: str
    run: Callable[[ScenarioSpec], ScenarioResult]
    goal: Callable[[ScenarioSpec, dict], Goal | None]
    default_duration_s: float
    quick_duration_s: float
    options: tuple[ScenarioOption, ...] = ()
    min_duration_s: float = 2 * PERIOD
    min_duration_why: str = "at least two control periods"
    demo_runs: tuple[Mapping[str, Any], ...] = ({},)
    key: Callable[[Mapping[str, Any]], str] | None = None
    figure_ids: tuple[str, ...] = ()
    section: Callable[[Any, dict[str, Any]], Any] | None = None
    environment: Callable[[ScenarioSpec], tuple[list, list]] | None = None

    def __post_init__(self) -> None:
        if not self.name.isidentifier() or self.name != self.name.lower():
            raise InputError(f"scenario name {self.name!r}: expected a lower-case identifier such as handshake")
        names = [o.name for o in self.options]
        if len(set(names)) != len(names):
            raise InputError(f"scenario {self.name}: option names repeat: {names}")
        taken = sorted(set(names) & set(ScenarioSpec.__slots__))
        if taken:
            raise InputError(f"scenario {self.name}: options {taken} would shadow ScenarioSpec fields; rename them")
        if not (2 * PERIOD <= self.min_duration_s <= min(self.default_duration_s, MAX_DURATION_S)):
            raise InputError(f"scenario {self.name}: min_duration_s {self.min_duration_s} must be within "
                             f"{2 * PERIOD:g}..{self.default_duration_s:g} s (its default length)")
        if not (self.min_duration_s <= self.quick_duration_s <= MAX_DURATION_S):
            raise InputError(f"scenario {self.name}: quick_duration_s {self.quick_duration_s} is below its "
                             f"minimum {self.min_duration_s:g} s")

    def key_of(self, spec: Mapping[str, Any]) -> str:
        """The comparison key of a spec dict (e.g. a scenario log's metadata)."""
        if _name_of(spec) != self.name:
            raise InputError(f"a {_name_of(spec)} spec given to scenario {self.name}")
        if self.key is not None:
            return self.key(spec)
        values = [spec.get(o.name, o.default) for o in self.options]
        return "_".join([self.name] + [f"{v:g}" if isinstance(v, float) else str(v) for v in values])
