"""``--friction auto``: each joint's friction set chosen by cross-validation on the training data.

The fit accumulates its normal equations once, for a *wide* model holding every term of every
candidate (:func:`wide_model`; its columns are collinear on purpose, it is never fitted); a
candidate's sums are a selection of those columns (:meth:`NormalEquations.select`), so trying
a set costs QPs, not passes over the data.

The choice (:func:`choose_friction`), on the folds and with the prior of
:mod:`sysid.estimation.select` (whole training files when there are several, else time
blocks; validation files are never seen):

1. every candidate of :data:`FRICTION_CANDIDATES` on every joint at once, scored joint by joint
   (a joint moving one way only is not offered sets with two dry terms, load-dependent Coulomb
   among them, see :func:`choose_friction`):
   the held-out RMSE of each joint's raw torque (a joint's friction enters its own row only);
2. each joint takes the candidate with its smallest held-out RMSE — or, among those within
   :data:`PARSIMONY` (1 %) of it, the one with the fewest terms (the default first);
3. that mixed model is scored as a whole and kept only when its total held-out RMSE is no
   worse than the best uniform candidate's (the inertial parameters are shared: choices made
   joint by joint could interact), else the best uniform candidate is kept.

Every score goes to params.json (``fit.selection.friction``), stderr and the report.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from sysid.errors import SolverError
from sysid.estimation.bounds import Bounds
from sysid.estimation.fit import FitOptions
from sysid.estimation.select import cv_joint_rmse
from sysid.model.robot import RobotSpec
from sysid.regressor.friction import (DEFAULT_COULOMB_EPS, DEFAULT_STRIBECK_VELOCITY, DEFAULT_TERMS, TERM_BY_NAME,
                                      TERMS, FrictionModel, resolve_terms)
from sysid.regressor.normal_equations import NormalEquations
from sysid.regressor.regressor import Regressor

__all__ = ["FRICTION_CANDIDATES", "PARSIMONY", "AUTO", "is_auto", "auto_extras", "wide_model", "set_label",
           "choose_friction", "auto_friction"]

#: The word that asks for the choice.
AUTO = "auto"
#: Friction sets ``--friction auto`` chooses from, per joint (the first is the default model).
FRICTION_CANDIDATES: tuple[tuple[str, ...], ...] = (
    DEFAULT_TERMS,              # viscous + Coulomb (the paper's)
    ("fv", "fc", "fo"),         # + a constant offset (sensor bias, cabling)
    ("fv", "fcp", "fcn"),       # asymmetric Coulomb (replaces Coulomb + offset)
    ("fv", "fc", "fs"),         # + Stribeck breakaway
    ("fv", "fc", "fl"),         # + load-dependent Coulomb (not offered to one-way joints: two dry terms)
)
#: A richer set must lower the held-out RMSE by more than this fraction to replace a smaller one.
#: Measured on simulated ever6 (true friction: viscous + Coulomb, quick demo recordings): without
#: a margin the richer sets won on 3 of 6 joints by 0.001-0.05 % of the RMSE, and the held-out
#: error of that choice was 0.04 % worse than the default's: differences that small are noise.
PARSIMONY: float = 0.01


def is_auto(friction: object) -> bool:
    """Whether a FitSettings.friction value asks for ``--friction auto``."""
    return isinstance(friction, tuple) and AUTO in friction


def auto_extras(friction: tuple[str, ...]) -> tuple[str, ...]:
    """Terms added to every candidate (``auto,armature`` -> Ia)."""
    return resolve_terms([t for t in friction if t != AUTO], "--friction auto")


def wide_model(joints: Sequence[str], extras: tuple[str, ...] = (), coulomb_eps: float = DEFAULT_COULOMB_EPS,
               stribeck_velocity: float = DEFAULT_STRIBECK_VELOCITY) -> FrictionModel:
    """Every candidate's terms on every joint (collinear: for accumulation and selection only)."""
    every = {t for c in FRICTION_CANDIDATES for t in c} | set(extras)
    terms = tuple(t for t in TERMS if t in every)
    return FrictionModel(tuple(joints), tuple(terms for _ in joints), coulomb_eps, stribeck_velocity, exclusive=False)


def set_label(terms: Sequence[str]) -> str:
    """``viscous,coulomb``-style name of a set (its ``--friction`` words)."""
    words: list[str] = []
    for t in terms:
        if TERM_BY_NAME[t].option not in words:
            words.append(TERM_BY_NAME[t].option)
    return ",".join(words)


def _score(robot: RobotSpec, model: FrictionModel, folds: Sequence[NormalEquations],
           make_bounds: Callable[[Regressor], Bounds], options: FitOptions) -> np.ndarray | None:
    reg = Regressor(robot, model)
    try:
        return cv_joint_rmse(reg, [f.select(reg.names) for f in folds], make_bounds(reg), options, reg.base)
    except SolverError:
        return None


def _total(rmse: np.ndarray) -> float:
    return math.sqrt(float(np.mean(rmse**2)))  # every joint has the same held-out sample count


def _parsimonious(candidates: Sequence[int], score: Callable[[int], float], sets: Sequence[tuple]) -> int:
    """The candidate with the fewest terms among those within :data:`PARSIMONY` of the best (0 if none)."""
    if not candidates:
        return 0
    best = min(score(k) for k in candidates)
    near = [k for k in candidates if score(k) <= (1.0 + PARSIMONY) * best]
    return min(near, key=lambda k: (len(sets[k]), score(k)))


def _offered(terms: Sequence[str], one_way: bool) -> bool:
    """A set is tried on a joint unless it holds two dry terms and the joint moves one way only."""
    return not (one_way and sum(TERM_BY_NAME[t].dry for t in terms) > 1)


def choose_friction(robot: RobotSpec, wide: FrictionModel, folds: Sequence[NormalEquations],
                    make_bounds: Callable[[Regressor], Bounds], options: FitOptions,
                    extras: tuple[str, ...] = (), one_way: Sequence[str] = ()) -> tuple[FrictionModel, dict]:
    """Each joint's friction set by cross-validated held-out error (see the module docstring).

    Args:
        robot: the robot being fitted.
        wide: the model the folds were accumulated with (:func:`wide_model`).
        folds: the held-out blocks' normal equations (>= 2), of the wide model's columns.
        make_bounds: the fit's bounds of a candidate's regressor.
        options: the QP settings of the cross-validation (the prior already chosen).
        extras: terms added to every candidate (armature).
        one_way: joints that move one way only in the training data: sets with two dry terms
            (Coulomb + offset, asymmetric, Coulomb + load) are not offered to them: the training
            data cannot separate those terms, and every fold is one-way too, so cross-validation
            cannot see the error they make on motion the other way (measured on the Kinova
            torque-sensor logs: asymmetric chosen on two joints, held-out error 1e7 times the
            torque; ``viscous,coulomb,load`` on every joint: held-out 23.5 % against 21.9 %).

    Returns:
        The chosen model, and the ``fit.selection.friction`` block: ``chosen`` (joint -> set),
        ``scores_rmse_Nm`` (joint -> set -> held-out RMSE [N·m], None where a fit failed or the
        set was not offered), ``not_offered`` (joint -> sets), ``total_rmse_Nm`` (set, the set
        where offered and the default elsewhere, or ``per-joint`` -> total), ``folds``, ``reason``.

    Raises:
        SolverError: every candidate's fit failed.
    """
    joints = robot.joints
    kw = {"coulomb_eps": wide.coulomb_eps, "stribeck_velocity": wide.stribeck_velocity}
    sets = [tuple(t for t in TERMS if t in set(c) | set(extras)) for c in FRICTION_CANDIDATES]
    labels = [set_label(c) for c in sets]
    offered = [[_offered(c, j in one_way) for c in sets] for j in joints]

    def model(pick: Sequence[int]) -> FrictionModel:
        return FrictionModel(joints, tuple(sets[k] for k in pick), **kw)

    uniform = [[k if offered[i][k] else 0 for i in range(len(joints))] for k in range(len(sets))]
    scores = [_score(robot, model(pick), folds, make_bounds, options) for pick in uniform]
    ok = [k for k, sc in enumerate(scores) if sc is not None]
    if not ok:
        raise SolverError("--friction auto: every candidate's cross-validation fit failed; give --friction terms")
    totals = {labels[k]: _total(scores[k]) for k in ok}
    best_uniform = _parsimonious(ok, lambda k: totals[labels[k]], sets)
    pick = [_parsimonious([k for k in ok if offered[i][k]], lambda k: scores[k][i], sets) for i in range(len(joints))]
    if pick == uniform[best_uniform]:
        how, final = f"{labels[best_uniform]} (where offered)", totals[labels[best_uniform]]
    else:
        mixed = _score(robot, model(pick), folds, make_bounds, options)
        totals["per-joint"] = None if mixed is None else _total(mixed)
        if mixed is not None and totals["per-joint"] <= totals[labels[best_uniform]]:
            how, final = "per joint", totals["per-joint"]
        else:
            pick = uniform[best_uniform]
            how = (f"{labels[best_uniform]} (where offered; the per-joint mix scored "
                   f"{'a failed fit' if mixed is None else format(totals['per-joint'], '.4g') + ' N·m'}, worse)")
            final = totals[labels[best_uniform]]
    chosen = model(pick)
    per_joint = {j: {labels[k]: (None if scores[k] is None or not offered[i][k] else float(scores[k][i]))
                     for k in range(len(sets))} for i, j in enumerate(joints)}
    not_offered = {j: [labels[k] for k in range(len(sets)) if not offered[i][k]] for i, j in enumerate(joints)
                   if not all(offered[i])}
    default = f"{totals[labels[0]]:.4g} N·m" if labels[0] in totals else "failed"
    block = {"chosen": {j: set_label(t) for j, t in zip(joints, chosen.terms)},
             "scores_rmse_Nm": per_joint, "not_offered": not_offered, "total_rmse_Nm": totals, "folds": len(folds),
             "reason": f"{how}: cross-validated RMSE {final:.4g} N·m (default {labels[0]}: {default})"
                       + (f"; not offered to the one-way joints {sorted(not_offered)}: sets with two dry terms"
                          if not_offered else "")}
    return chosen, block


def auto_friction(robot: RobotSpec, default: Regressor, wide: FrictionModel, folds: Sequence[NormalEquations],
                  make_bounds: Callable[[Regressor], Bounds], options: FitOptions, extras: tuple[str, ...] = (),
                  one_way: Sequence[str] = ()) -> tuple[Regressor, dict]:
    """The fit's regressor under ``--friction auto`` and the ``fit.selection.friction`` block.

    Args:
        robot, wide, make_bounds, options, extras, one_way: as :func:`choose_friction`.
        default: the default set's regressor, kept when there are fewer than 2 folds.
        folds: the held-out blocks (empty or one: no cross-validation possible).
    """
    if len(folds) < 2:
        return default, {"chosen": {j: set_label(t) for j, t in zip(robot.joints, default.friction.terms)},
                         "reason": "too few files or samples for cross-validation: the default set"}
    model, block = choose_friction(robot, wide, folds, make_bounds, options, extras, one_way)
    return (default if model.terms == default.friction.terms else Regressor(robot, model)), block
