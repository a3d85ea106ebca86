"""Joint friction and motor terms that sit beside the rigid-body regressor: one table.

Per joint, eq. 2 of the EveR6 paper with optional extras, each a linear term ``θ·c(q̇, q̈, q)``::

    tau_f = fv*dq + fc*s(dq) + fo + Ia*ddq + fs*s(dq)*exp(-(dq/vs)^2) + fcp*s+(dq) + fcn*s-(dq)
            + fl*s(dq)*|g(q)|

Every term is one :class:`FrictionTerm` of :data:`FRICTION_TERMS`: its parameter suffix
(``joint2.fv``), its regressor column (the same function in the numeric regressor, the CasADi
one, the simulated robot, the runtime models and the export's cost check), its sign rule, its
nominal value, its URDF/MJCF mapping (or why the format cannot hold it) and its report label.
Every site iterates over the table; adding a term is one entry here plus its tests.

* ``fv`` viscous [N·m·s/rad]; ``fc`` Coulomb [N·m]; ``fo`` a constant offset [N·m] (current
  sensor bias, unbalanced cabling); ``Ia`` the armature [kg·m²] (rotor inertia through the
  gear, N²·J_rotor: applied through the mass matrix, not as a friction force).
* ``fs`` **Stribeck** [N·m]: the breakaway excess over the Coulomb level, an exponential bump
  ``s(q̇)·exp(-(q̇/vs)²)`` (Armstrong's Gaussian form; with ``fc`` the static level is
  ``fc + fs``). The Stribeck velocity ``vs`` is fixed, not fitted (the model stays linear):
  default :data:`DEFAULT_STRIBECK_VELOCITY` = 0.1 rad/s, twice the Coulomb smoothing ε so the
  bump is not swallowed by the tanh, and within the 0.01–0.1 rad/s range reported for geared
  joints; set it per run (``--stribeck-velocity``).
* ``fcp``/``fcn`` **asymmetric Coulomb** [N·m]: separate levels for positive and negative
  motion, ``fcp·max(s, 0) + fcn·min(s, 0)`` (both ≥ 0). Since ``max(s,0) + min(s,0) = s`` the
  pair spans Coulomb, and at speed it spans Coulomb + offset: it *replaces* them (a joint
  carrying it may not carry ``fc`` or ``fo``, :attr:`FrictionTerm.excludes`), so the set stays
  identifiable. A joint that moves one way only leaves one of the pair unidentified; the data
  diagnostics say so.
* ``fl`` **load-dependent Coulomb** [N·m/N·m, dimensionless]: Coulomb friction growing with
  the load the gears carry, ``s(q̇_i)·|g_i(q)|`` with ``g`` the generalized gravity torque of the
  **nominal** (CAD) model (:class:`sysid.regressor.load.NominalGravity`). The load is the
  gravity torque, not the full inertial one: it depends on q alone (measured to the encoder's
  resolution), whereas ``M(q)q̈`` would bring the filtered, noisy q̈ into a column that
  multiplies the dry-friction switch; on identification motions of real arms gravity carries
  most of the joint torque. It is the nominal model's gravity so that the column is known
  before the fit (linear in ``fl``) and the simulated robot applies the same law. A joint whose
  nominal gravity torque is zero everywhere (a vertical first axis) has a zero column: the
  base-parameter rank leaves ``fl`` unidentified there. No URDF/MJCF element holds it.

A column sees one joint's samples as :class:`JointSamples`: its velocity and acceleration and,
for terms that need it (:attr:`FrictionTerm.needs_gravity`), the nominal gravity torque of that
joint, which the site computes once (numeric: :class:`~sysid.regressor.load.NominalGravity`;
CasADi: the symbolic regressor's own gravity) only when a model holds such a term.

The Coulomb shape ``s`` is ``sign`` in the paper; sysid uses the smooth ``tanh(dq / eps)``
(``eps`` = ``coulomb_eps`` rad/s, 0 gives ``sign``), the same function in the regressor and in
the simulated robot, so the model has no kink for an integrator to trip on. The default eps =
0.05 rad/s (≈ 3°/s; 96 % of the Coulomb level at 0.1 rad/s) stands for the pre-sliding regime
in which gear friction builds up over a small velocity range rather than switching at once.
It also matters for identification at the paper's 100 Hz: a sharper switch makes the arm's
acceleration jump at every velocity reversal faster than 100 Hz samples can resolve, and that
unresolvable content shows up as model error (measured: validation RMSE 13 % above the
current-noise floor with eps = 0.01, 2 % with eps = 0.05, ever6 paper preset).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from sysid.errors import InputError

__all__ = ["JointSamples", "FrictionTerm", "FRICTION_TERMS", "TERM_BY_NAME", "FrictionModel", "FrictionLaw", "TERMS",
           "DEFAULT_TERMS", "DEFAULT_COULOMB_EPS", "DEFAULT_STRIBECK_VELOCITY", "coulomb_shape", "resolve_terms",
           "term_options"]

#: Default velocity scale of the smooth Coulomb shape [rad/s].
DEFAULT_COULOMB_EPS: float = 0.05
#: Default Stribeck velocity vs [rad/s] (see the module docstring).
DEFAULT_STRIBECK_VELOCITY: float = 0.1


def coulomb_shape(dq: np.ndarray, eps: float = DEFAULT_COULOMB_EPS, ops: Any = np) -> np.ndarray:
    """The Coulomb friction shape s(dq): ``tanh(dq/eps)``, or ``sign(dq)`` when eps == 0.

    Args:
        dq: joint velocities [rad/s], any shape (or a CasADi expression with ``ops=casadi``).
        eps: velocity scale [rad/s] (>= 0).
        ops: the math module (numpy, or casadi for the symbolic regressor).
    """
    if ops is np:
        dq = np.asarray(dq, dtype=float)
    return ops.sign(dq) if eps == 0.0 else ops.tanh(dq / eps)


class JointSamples(NamedTuple):
    """What a friction column sees of a joint: elementwise samples, all of one shape (a named
    tuple: built once per column evaluation, also in the simulator's inner loop).

    Attributes:
        dq: velocities [rad/s] ((N,) of one joint, (..., n) of every joint, or CasADi).
        ddq: accelerations [rad/s²] (same shape, or a scalar).
        gravity_torque: the nominal model's gravity torque g(q) [N·m] at the same samples, or
            None where no term of the model needs it.
    """

    dq: Any
    ddq: Any = 0.0
    gravity_torque: Any = None

    def gravity(self) -> Any:
        """The nominal gravity torque [N·m].

        Raises:
            InputError: it was not given (a load-dependent term evaluated without positions).
        """
        if self.gravity_torque is None:
            raise InputError("load-dependent Coulomb friction (fl) needs the joint positions and the nominal "
                             "model's gravity torque; pass q (and the robot's nominal model)")
        return self.gravity_torque


@dataclass(frozen=True)
class FrictionTerm:
    """One friction/motor term of a joint: ``tau_i += value · column(q̇_i, q̈_i, g_i(q))``.

    Attributes:
        name: parameter suffix (``joint2.fv``), also its key in params.json.
        option: the ``--friction`` word selecting it (several terms may share one word).
        label: report label; unit: the parameter's SI unit.
        column: ``column(ops, x, model) -> c`` of a joint's samples ``x`` (:class:`JointSamples`;
            a scalar broadcasts); ``ops`` is numpy or casadi, ``model`` the :class:`FrictionModel`
            (or :class:`FrictionLaw`).
        slope: ``slope(value, law)``: largest ``|d(value·c)/dq̇|`` [N·m·s/rad] over every state
            (the simulator's step size; ``law`` a :class:`FrictionLaw`).
        force_slope: ``force_slope(value, x, model)``: ``d(value·c)/dq̇`` [N·m·s/rad] at samples x
            (numpy), for the excitation's Jacobians.
        needs_gravity: the column reads the nominal gravity torque (``x.gravity()``).
        gravity_slope: for such a term, ``gravity_slope(value, x, model)``: ``d(value·c)/dg``
            (numpy), which the excitation's Jacobians chain with ``dg/dq``.
        in_mass_matrix: the term acts through the mass matrix (armature), not as a friction force.
        nonnegative: the sign rule: the value is >= 0 (dissipative), else free.
        box_relative: a ``--bounds F%`` box is ``nominal·(1 ± F)`` (else only the sign rule applies).
        motors_key: the motors file's ``friction:`` key of its nominal value (None: nominal 0 or
            from ``nominal_from``).
        nominal_from: a motors-file key whose value is this term's nominal (asymmetric from coulomb).
        urdf: ``(attribute, weight)`` of ``<dynamics>`` it adds to, or None; mjcf: the same for
            the MJCF joint (``damping``, ``frictionloss``, ``armature``).
        not_exported: what URDF/MJCF lack for it, completing "<format> has ..." (listed in an export's
            provenance), or "".
        excludes: terms a joint carrying this one may not carry (their columns are collinear).
        direction: +1/-1 for a term seen only in positive/negative motion (0: both).
        dry: once |q̇| ≫ ε the column is a constant (Coulomb, offset, each asymmetric level) or,
            for the load term, ``±|g(q)|``: the nominal gravity torque up to its sign wherever g
            keeps it, which the links' masses and first moments absorb. In motion one way only,
            two dry terms of a joint are not separable.
    """

    name: str
    option: str
    label: str
    unit: str
    column: Callable[[Any, JointSamples, Any], Any]
    slope: Callable[[np.ndarray, Any], np.ndarray]
    force_slope: Callable[[Any, JointSamples, Any], Any]
    needs_gravity: bool = False
    gravity_slope: Callable[[Any, JointSamples, Any], Any] | None = None
    in_mass_matrix: bool = False
    nonnegative: bool = True
    box_relative: bool = False
    motors_key: str | None = None
    nominal_from: str | None = None
    urdf: tuple[str, float] | None = None
    mjcf: tuple[str, float] | None = None
    not_exported: str = ""
    excludes: tuple[str, ...] = ()
    direction: int = 0
    dry: bool = False

    def nominal(self, spec: Any, armature: float) -> float:
        """Nominal value from a joint's :class:`sysid.model.drives.FrictionSpec` and armature [kg·m²]."""
        if self.in_mass_matrix:
            return float(armature)
        key = self.motors_key or self.nominal_from
        return float(getattr(spec, key)) if key else 0.0

    def lower_bound(self) -> float:
        """The sign rule as a lower bound: 0 or -inf."""
        return 0.0 if self.nonnegative else -math.inf


def _shape(ops: Any, dq: Any, model: FrictionModel) -> Any:
    return coulomb_shape(dq, model.coulomb_eps, ops)


def _coulomb_slope(value: np.ndarray, model: FrictionModel) -> np.ndarray:
    return value / model.coulomb_eps if model.coulomb_eps > 0 else value * math.inf


def _shape_slope(value: Any, dq: np.ndarray, model: FrictionModel) -> Any:
    """d(value·s)/dq̇ (0 for sign)."""
    eps = model.coulomb_eps
    return value * (1.0 - coulomb_shape(dq, eps) ** 2) / eps if eps > 0.0 else 0.0 * dq


def _stribeck_slope(value: Any, dq: np.ndarray, model: FrictionModel) -> Any:
    bump = np.exp(-(dq / model.stribeck_velocity) ** 2)
    return _shape_slope(value, dq, model) * bump - value * coulomb_shape(dq, model.coulomb_eps) * bump * 2.0 * dq \
        / model.stribeck_velocity**2


def _side_slope(sign: float) -> Callable[[Any, JointSamples, Any], Any]:
    def slope(value: Any, x: JointSamples, model: Any) -> Any:
        return 0.5 * (1.0 + sign * np.sign(x.dq)) * _shape_slope(value, x.dq, model)
    return slope


def _load_slope(value: np.ndarray, law: Any) -> np.ndarray:
    """Largest |d(fl·s·|g|)/dq̇|: the Coulomb slope times the bound of |g| over every configuration."""
    return _coulomb_slope(value, law) * law.gravity_bound() if np.any(value) else 0.0 * value


#: The table, in column order (the order of a joint's terms and of params.json's friction block).
FRICTION_TERMS: tuple[FrictionTerm, ...] = (
    FrictionTerm("fv", "viscous", "viscous friction", "N·m·s/rad",
                 column=lambda ops, x, m: x.dq, slope=lambda v, m: v, force_slope=lambda v, x, m: v,
                 motors_key="viscous", urdf=("damping", 1.0), mjcf=("damping", 1.0)),
    FrictionTerm("fc", "coulomb", "Coulomb friction", "N·m",
                 column=lambda ops, x, m: _shape(ops, x.dq, m), slope=_coulomb_slope,
                 force_slope=lambda v, x, m: _shape_slope(v, x.dq, m),
                 motors_key="coulomb", urdf=("friction", 1.0), mjcf=("frictionloss", 1.0), dry=True),
    FrictionTerm("fo", "offset", "torque offset", "N·m",
                 column=lambda ops, x, m: 1.0, slope=lambda v, m: 0.0 * v, force_slope=lambda v, x, m: 0.0,
                 nonnegative=False, motors_key="offset", dry=True,
                 not_exported="no element (apply it as a constant joint torque, MuJoCo's qfrc_applied)"),
    FrictionTerm("Ia", "armature", "armature", "kg·m²",
                 column=lambda ops, x, m: x.ddq, slope=lambda v, m: 0.0 * v, force_slope=lambda v, x, m: 0.0,
                 in_mass_matrix=True, box_relative=True, mjcf=("armature", 1.0),
                 not_exported="no URDF element (add it to the mass matrix diagonal)"),
    FrictionTerm("fs", "stribeck", "Stribeck breakaway", "N·m",
                 column=lambda ops, x, m: _shape(ops, x.dq, m) * ops.exp(-(x.dq / m.stribeck_velocity) ** 2),
                 slope=_coulomb_slope, force_slope=lambda v, x, m: _stribeck_slope(v, x.dq, m),
                 not_exported="no element for the breakaway bump fs*s(dq)*exp(-(dq/vs)^2): dropped"),
    FrictionTerm("fcp", "asymmetric", "Coulomb, positive motion", "N·m",
                 column=lambda ops, x, m: 0.5 * (_shape(ops, x.dq, m) + abs(_shape(ops, x.dq, m))),
                 slope=_coulomb_slope, force_slope=_side_slope(1.0), nominal_from="coulomb",
                 urdf=("friction", 0.5), mjcf=("frictionloss", 0.5),
                 not_exported="one dry-friction level only: exported as the mean of fcp and fcn",
                 excludes=("fc", "fo"), direction=1, dry=True),
    FrictionTerm("fcn", "asymmetric", "Coulomb, negative motion", "N·m",
                 column=lambda ops, x, m: 0.5 * (_shape(ops, x.dq, m) - abs(_shape(ops, x.dq, m))),
                 slope=_coulomb_slope, force_slope=_side_slope(-1.0), nominal_from="coulomb",
                 urdf=("friction", 0.5), mjcf=("frictionloss", 0.5),
                 not_exported="one dry-friction level only: exported as the mean of fcp and fcn",
                 excludes=("fc", "fo"), direction=-1, dry=True),
    FrictionTerm("fl", "load", "load-dependent Coulomb", "N·m/N·m",
                 column=lambda ops, x, m: _shape(ops, x.dq, m) * abs(x.gravity()), slope=_load_slope,
                 force_slope=lambda v, x, m: _shape_slope(v, x.dq, m) * np.abs(x.gravity()),
                 needs_gravity=True, gravity_slope=lambda v, x, m: v * coulomb_shape(x.dq, m.coulomb_eps)
                 * np.sign(x.gravity()), motors_key="load_coulomb", dry=True,
                 not_exported="no element for Coulomb friction proportional to the nominal gravity torque "
                              "fl*s(dq)*|g(q)|: dropped"),
)
#: Term by parameter suffix.
TERM_BY_NAME: dict[str, FrictionTerm] = {t.name: t for t in FRICTION_TERMS}
#: Friction/motor terms in column order; the suffix of their parameter names (``joint2.fv``).
TERMS: tuple[str, ...] = tuple(t.name for t in FRICTION_TERMS)
#: The default per-joint model: viscous and Coulomb, as in the paper.
DEFAULT_TERMS: tuple[str, ...] = ("fv", "fc")


def term_options() -> dict[str, tuple[str, ...]]:
    """``--friction`` word -> the terms it selects (``asymmetric`` -> fcp, fcn)."""
    out: dict[str, tuple[str, ...]] = {}
    for term in FRICTION_TERMS:
        out[term.option] = out.get(term.option, ()) + (term.name,)
    return out


def resolve_terms(words: Iterable[str], where: str = "friction") -> tuple[str, ...]:
    """Terms from ``--friction`` words or suffixes, in table order.

    Raises:
        InputError: an unknown word, or terms that exclude each other (asymmetric with coulomb).
    """
    options = term_options()
    chosen: set[str] = set()
    unknown = []
    for word in (w.strip() for w in words):
        if word in options:
            chosen.update(options[word])
        elif word in TERM_BY_NAME:
            chosen.add(word)
        elif word:
            unknown.append(word)
    if unknown:
        raise InputError(f"{where}: unknown term(s) {unknown}; use {', '.join(options)}")
    return tuple(t for t in TERMS if t in chosen)


def _clash(terms: Iterable[str]) -> str | None:
    terms = tuple(terms)
    for t in terms:
        bad = [x for x in TERM_BY_NAME[t].excludes if x in terms]
        if bad:
            return (f"{TERM_BY_NAME[t].option} ({t}) replaces {', '.join(TERM_BY_NAME[x].option for x in bad)}: "
                    "their columns are collinear; drop one")
    return None


@dataclass(frozen=True)
class FrictionModel:
    """Which friction/motor terms each joint has.

    Attributes:
        joints: joint names, in the robot's order.
        terms: per joint, a tuple of terms from :data:`TERMS` (in that order).
        coulomb_eps: velocity scale of the smooth Coulomb shape [rad/s].
        stribeck_velocity: Stribeck velocity vs of the ``fs`` term [rad/s] (> 0).
        exclusive: refuse terms that exclude each other (False only for the wide model that
            ``--friction auto`` accumulates once and selects candidates from).
    """

    joints: tuple[str, ...]
    terms: tuple[tuple[str, ...], ...]
    coulomb_eps: float = DEFAULT_COULOMB_EPS
    stribeck_velocity: float = DEFAULT_STRIBECK_VELOCITY
    exclusive: bool = True

    def __post_init__(self) -> None:
        if len(self.joints) != len(self.terms):
            raise InputError(f"friction model: {len(self.joints)} joints but {len(self.terms)} term lists")
        for joint, terms in zip(self.joints, self.terms):
            unknown = [t for t in terms if t not in TERMS]
            if unknown:
                raise InputError(f"friction model of {joint}: unknown term(s) {unknown}; choose from {list(TERMS)}")
            if tuple(t for t in TERMS if t in terms) != tuple(terms):
                raise InputError(f"friction model of {joint}: terms {list(terms)} must be unique and in order {TERMS}")
            clash = _clash(terms) if self.exclusive else None
            if clash:
                raise InputError(f"friction model of {joint}: {clash}")
        if not (math.isfinite(self.coulomb_eps) and self.coulomb_eps >= 0.0):
            raise InputError(f"coulomb_eps must be >= 0 rad/s, got {self.coulomb_eps!r}")
        if not (math.isfinite(self.stribeck_velocity) and self.stribeck_velocity > 0.0):
            raise InputError(f"--stribeck-velocity must be > 0 rad/s, got {self.stribeck_velocity!r}")

    @classmethod
    def uniform(cls, joints: Iterable[str], terms: Iterable[str] = DEFAULT_TERMS,
                coulomb_eps: float = DEFAULT_COULOMB_EPS,
                stribeck_velocity: float = DEFAULT_STRIBECK_VELOCITY) -> FrictionModel:
        """The same terms on every joint. Accepts the ``--friction`` words (viscous, coulomb, ...)."""
        joints = tuple(joints)
        ordered = resolve_terms(terms)
        return cls(joints, tuple(ordered for _ in joints), coulomb_eps, stribeck_velocity)

    @classmethod
    def per_joint(cls, joints: Iterable[str], terms: Mapping[str, Iterable[str]],
                  default: Iterable[str] = DEFAULT_TERMS, coulomb_eps: float = DEFAULT_COULOMB_EPS,
                  stribeck_velocity: float = DEFAULT_STRIBECK_VELOCITY) -> FrictionModel:
        """Terms chosen joint by joint; joints not in ``terms`` get ``default``."""
        joints = tuple(joints)
        unknown = sorted(set(terms) - set(joints))
        if unknown:
            raise InputError(f"friction model names unknown joint(s) {unknown}; the joints are {list(joints)}")
        default = tuple(default)
        out = tuple(resolve_terms(terms.get(joint, default)) for joint in joints)
        return cls(joints, out, coulomb_eps, stribeck_velocity)

    def to_dict(self) -> dict:
        """params.json's ``friction_model`` block (``stribeck_velocity`` only where a joint uses it)."""
        out = {"terms": dict(zip(self.joints, map(list, self.terms))), "coulomb_eps": self.coulomb_eps}
        if any("fs" in terms for terms in self.terms):
            out["stribeck_velocity"] = self.stribeck_velocity
        return out

    @classmethod
    def from_dict(cls, block: Mapping, joints: Iterable[str]) -> FrictionModel:
        """The model of a params.json ``friction_model`` block."""
        joints = tuple(joints)
        return cls(joints, tuple(tuple(block["terms"][j]) for j in joints), float(block["coulomb_eps"]),
                   float(block.get("stribeck_velocity", DEFAULT_STRIBECK_VELOCITY)))

    @property
    def names(self) -> tuple[str, ...]:
        """Parameter names, ``joint.term``, joint by joint."""
        return tuple(f"{j}.{t}" for j, terms in zip(self.joints, self.terms) for t in terms)

    def has(self, joint_index: int, term: str) -> bool:
        """Whether joint ``joint_index`` carries ``term``."""
        return term in self.terms[joint_index]

    @property
    def needs_gravity(self) -> bool:
        """Whether a joint carries a term whose column reads the nominal gravity torque (``fl``)."""
        return any(TERM_BY_NAME[t].needs_gravity for terms in self.terms for t in terms)

    def values(self, dq: np.ndarray, ddq: np.ndarray, gravity: np.ndarray | None = None) -> np.ndarray:
        """Per friction column c, its value on its own joint's row, (N, n_f).

        Args:
            dq: (N, n) joint velocities [rad/s]; ddq: (N, n) joint accelerations [rad/s²].
            gravity: (N, n) the nominal model's gravity torque g(q) [N·m]; needed only when
                :attr:`needs_gravity`.
        """
        dq = np.atleast_2d(np.asarray(dq, dtype=float))
        ddq = np.atleast_2d(np.asarray(ddq, dtype=float))
        g = None if gravity is None else np.atleast_2d(np.asarray(gravity, dtype=float))
        cols = [np.broadcast_to(TERM_BY_NAME[t].column(np, JointSamples(dq[:, i], ddq[:, i],
                                                                        None if g is None else g[:, i]), self),
                                dq.shape[:1])
                for i, terms in enumerate(self.terms) for t in terms]
        return np.stack(cols, axis=1) if cols else np.empty((dq.shape[0], 0))

    def columns(self, dq: np.ndarray, ddq: np.ndarray, gravity: np.ndarray | None = None) -> np.ndarray:
        """The friction block of the regressor.

        Args:
            dq: (N, n) joint velocities [rad/s].
            ddq: (N, n) joint accelerations [rad/s²].
            gravity: (N, n) nominal gravity torque [N·m] (see :meth:`values`).

        Returns:
            (N, n, n_f) with joint i's torque depending only on joint i's columns.
        """
        values = self.values(dq, ddq, gravity)
        out = np.zeros((values.shape[0], len(self.joints), values.shape[1]))
        rows = [i for i, terms in enumerate(self.terms) for _ in terms]
        out[:, rows, np.arange(len(rows))] = values
        return out

    def law(self, values: Mapping[str, Mapping[str, float]], gravity: Any = None) -> FrictionLaw:
        """The force law of per-joint values ``{joint: {term: value}}`` (missing terms: 0).

        Args:
            values: joint -> term -> value (SI).
            gravity: the nominal model's :class:`~sysid.regressor.load.NominalGravity`, needed
                when :attr:`needs_gravity`.
        """
        present = [t for t in TERMS if any(t in terms for terms in self.terms)]
        return FrictionLaw({t: np.array([float(values.get(j, {}).get(t, 0.0)) for j in self.joints])
                            for t in present}, self.coulomb_eps, self.stribeck_velocity, gravity)


# FrictionLaw evaluates this table: it lives in its own module and is re-exported here (it imports
# the names above, so the import comes last).
from sysid.regressor.friction_law import FrictionLaw  # noqa: E402
