"""What a physics engine gets from a fit: every identified link strictly physical, friction ≥ 0.

A fit's links are *consistent* when their pseudo-inertia is positive semi-definite up to
round-off (:data:`sysid.model.physical.CONSISTENCY_RTOL`). Engines are stricter:
MuJoCo recomputes the principal moments A, B, C of each body and refuses it when
``A + B < C`` by any amount — a link on the boundary of the cone (a flat body, where the LMI
fit lands) fails by round-off. Before writing, each consistent link is therefore moved just
inside: the eigenvalues of its second moment about the centre of mass, Σ_c = ½tr(I_c)·𝟙 − I_c
(σ₁ = (B + C − A)/2, ...), are raised to at least ``EXPORT_MARGIN · tr(Σ_c)``, i.e. every
triangle inequality holds with ``B + C − A ≥ EXPORT_MARGIN · (A + B + C)``. Mass and centre of
mass are kept. Friction coefficients that a solver left a hair below zero are set to 0.
Both projections are reported with their torque cost. A link that is not consistent at all is
not moved: it is refused (fix: ``--consistency lmi``) or, when the caller allows it, written
as identified with a warning.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from sysid.errors import InputError
from sysid.regressor.identified import IdentifiedModel
from sysid.model.physical import link_consistency
from sysid.regressor.friction import FRICTION_TERMS
from sysid.regressor.load import NominalGravity

__all__ = ["EXPORT_MARGIN", "FRICTION_ROUNDOFF", "LinkInertia", "EngineDynamics", "engine_dynamics",
           "project_inertia"]

#: Relative margin of the triangle inequality in exported links (see the module docstring).
#: MuJoCo's own eigen-decomposition was measured to lose 1e-12 of the trace; 1e-9 leaves a
#: thousandfold headroom and changes no torque above 1e-9 of the link's inertia.
EXPORT_MARGIN: float = 1e-9
#: A friction coefficient in [-FRICTION_ROUNDOFF, 0) is solver round-off and becomes 0; below
#: that it was identified negative (bounds that allow it) and is not physical [N·m, N·m·s/rad].
FRICTION_ROUNDOFF: float = 1e-6


@dataclass(frozen=True)
class LinkInertia:
    """One identified link as written: mass [kg], centre of mass [m] and inertia about it [kg·m²],
    both in the link (joint) frame."""

    link: str
    mass: float
    com: np.ndarray
    inertia: np.ndarray

    def __post_init__(self) -> None:
        if np.shape(self.com) != (3,) or np.shape(self.inertia) != (3, 3):
            raise ValueError(f"link {self.link}: com must be (3,) and inertia (3, 3)")


@dataclass(frozen=True)
class EngineDynamics:
    """The identified robot as an engine loads it.

    Attributes:
        links: per identified link, the inertia to write (projected where needed).
        friction: per joint ``{fv, fc, fo, Ia, ...}`` with fv, fc ≥ 0 (unless allowed otherwise).
        armature: (n,) reflected rotor inertia [kg·m²] (known + identified).
        projected: names of the links moved inside the cone and of the friction terms set to 0.
        projection_cost: largest torque change the projections make [N·m] over the sampled
            states (see :func:`engine_dynamics`).
        inconsistent: links (and joints with negative friction) that are not physical.
        warnings: what the caller should print.
    """

    links: tuple[LinkInertia, ...]
    friction: dict[str, dict[str, float]]
    armature: np.ndarray
    projected: tuple[str, ...] = ()
    projection_cost: float = 0.0
    inconsistent: tuple[str, ...] = ()
    warnings: tuple[str, ...] = field(default_factory=tuple)

    def summary(self) -> dict:
        """JSON-friendly figures of the projection."""
        return {"projected": list(self.projected), "projection_cost_nm": self.projection_cost,
                "inconsistent": list(self.inconsistent), "margin": EXPORT_MARGIN}


def project_inertia(inertia: np.ndarray, margin: float = EXPORT_MARGIN) -> np.ndarray:
    """(3, 3) inertia about the centre of mass with every Σ_c eigenvalue ≥ margin·tr(Σ_c).

    Args:
        inertia: (3, 3) symmetric inertia about the centre of mass [kg·m²] of a consistent link
            (Σ_c positive semi-definite up to round-off, tr(Σ_c) > 0).
        margin: relative floor of the Σ_c eigenvalues.
    """
    inertia = 0.5 * (inertia + inertia.T)
    sigma = 0.5 * np.trace(inertia) * np.eye(3) - inertia
    values, vectors = np.linalg.eigh(sigma)
    floor = margin * float(np.sum(np.maximum(values, 0.0)))
    if values[0] >= floor:
        return inertia
    sigma = vectors @ np.diag(np.maximum(values, floor)) @ vectors.T
    return np.trace(sigma) * np.eye(3) - sigma


def _sample_states(robot, count: int = 128, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(count, n) positions within the limits, |dq| ≤ min(limit, 2 rad/s), |ddq| ≤ min(limit, 10 rad/s²)."""
    rng = np.random.default_rng(seed)
    lim = robot.limit_arrays()
    lo = np.where(np.isfinite(lim["lower"]), lim["lower"], -np.pi)
    hi = np.where(np.isfinite(lim["upper"]), lim["upper"], np.pi)
    n = robot.dof
    q = lo + (hi - lo) * rng.uniform(size=(count, n))
    dq = np.minimum(lim["velocity"], 2.0) * rng.uniform(-1, 1, size=(count, n))
    ddq = np.minimum(lim["acceleration"], 10.0) * rng.uniform(-1, 1, size=(count, n))
    return q, dq, ddq


def engine_dynamics(robot, params: IdentifiedModel, allow_inconsistent: bool = False) -> EngineDynamics:
    """The links and friction of ``params`` made loadable, or a refusal.

    The projection cost is the largest change of joint torque (inverse dynamics plus friction)
    over 128 seeded states: positions uniform within the joint limits (±π where unlimited),
    |q̇| ≤ 2 rad/s, |q̈| ≤ 10 rad/s² (or the limits when lower).

    Args:
        robot: the :class:`sysid.model.RobotSpec` of the fit (``params.robot_spec()``).
        params: the identified parameters.
        allow_inconsistent: write non-physical links and negative friction as identified
            (with a warning) instead of refusing.

    Raises:
        InputError: a link has no positive mass; or a link is not physically consistent, or a
            friction coefficient is negative beyond round-off, and ``allow_inconsistent`` is False.
    """
    model = params.pinocchio_model(robot)  # also checks the joints match
    phi = params.link_parameters()
    checks = link_consistency(params.links, phi)
    links, projected, inconsistent, warnings = [], [], [], []
    projected_model = model.copy()
    for k, (link, check) in enumerate(zip(params.links, checks)):
        if not phi[10 * k] > 0:  # no centre of mass to write, even on request
            raise InputError(f"identified mass of {link} is {phi[10 * k]:.4g} kg, not representable in a URDF or "
                             "MJCF; re-fit with --consistency lmi")
        inertia = pin.Inertia.FromDynamicParameters(phi[10 * k: 10 * k + 10])
        mass, com, ic = float(inertia.mass), np.array(inertia.lever), np.array(inertia.inertia)
        trace_ok = mass > 0 and np.trace(ic) > 0
        if not (check.consistent and trace_ok):
            inconsistent.append(link)
        else:
            new = project_inertia(ic)
            if not np.array_equal(new, ic):
                projected.append(link)
                ic = new
                projected_model.inertias[k + 1] = pin.Inertia(mass, com, ic)
        links.append(LinkInertia(link, mass, com, ic))
    friction = {j: dict(terms) for j, terms in params.friction.items()}
    dissipative = [t.name for t in FRICTION_TERMS if t.nonnegative and not t.in_mass_matrix]
    for joint in params.joints:
        for term in (t for t in dissipative if t in friction[joint]):
            value = friction[joint][term]
            if value >= 0:
                continue
            if value >= -FRICTION_ROUNDOFF:
                friction[joint][term] = 0.0
                projected.append(f"{joint}.{term}")
            else:
                inconsistent.append(f"{joint}.{term}")
    if inconsistent and not allow_inconsistent:
        bad_links = [x for x in inconsistent if "." not in x]
        bad_friction = [x for x in inconsistent if "." in x]
        what = []
        if bad_links:
            what.append(f"link(s) {bad_links} are not physically consistent (pseudo-inertia not positive "
                        "semi-definite, or no mass)")
        if bad_friction:
            what.append(f"friction {bad_friction} is negative")
        raise InputError(f"{'; '.join(what)}: engines would refuse the model or load negative inertia; re-fit with "
                         "--consistency lmi (and friction bounds >= 0), or export with --allow-inconsistent")
    if inconsistent:
        warnings.append(f"writing non-physical {inconsistent} as identified (--allow-inconsistent): MuJoCo refuses "
                        "such links and simulators may diverge")
    cost = _projection_cost(robot, model, projected_model, params, friction) if projected else 0.0
    if projected:
        warnings.append(f"moved {projected} inside the physical cone (margin {EXPORT_MARGIN:g}) / to zero friction: "
                        f"torque changes by at most {cost:.2g} N·m")
    return EngineDynamics(tuple(links), friction, params.armature(), tuple(projected), cost, tuple(inconsistent),
                          tuple(warnings))


def _projection_cost(robot, model: pin.Model, projected: pin.Model, params: IdentifiedModel,
                     friction: dict[str, dict[str, float]]) -> float:
    q, dq, ddq = _sample_states(robot)
    fm = params.friction_model()
    change = {j: {t: friction[j].get(t, 0.0) - v for t, v in params.friction[j].items()}
              for j in params.joints}
    law = fm.law(change, NominalGravity(robot.model) if fm.needs_gravity else None)
    data_a, data_b = model.createData(), projected.createData()
    worst = 0.0
    for k in range(len(q)):
        delta = pin.rnea(projected, data_b, q[k], dq[k], ddq[k]) - pin.rnea(model, data_a, q[k], dq[k], ddq[k])
        delta = delta + law.torque(dq[k], q=q[k])
        worst = max(worst, float(np.max(np.abs(delta))))
    return worst
