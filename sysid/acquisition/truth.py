"""The "true" robot of a simulation: the nominal model, perturbed and physically consistent.

A fit is only tested if the data come from a robot that differs from the model the fit
starts from. :func:`draw_true_robot` draws one from a seed, link by link:

1. **Principal axes.** The body is rotated about its centre of mass by a random rotation
   of angle ``<= axis_deg`` (uniform axis): mass and COM stay, the rotational inertia about
   the COM becomes ``R I_c Rᵀ`` (same principal moments, tilted axes).
2. **Mass, COM and principal moments.** The pseudo-inertia about the link origin
   ``J = [[Σ, h], [hᵀ, m]]`` (``Σ = ½ tr(I)·1 - I`` the second moments of the mass
   distribution, ``h = m·c``) is mapped to ``D J D`` with ``D = diag(√(1+u_x), √(1+u_y),
   √(1+u_z), √(1+u_m))`` and ``u ~ U[-r, r]``: the mass scales by ``1+u_m``, the body
   stretches along the link axes, the COM and the principal moments move with it.

Both steps are congruences of J, so J stays positive definite: the true robot is physically
consistent (positive mass, and the principal moments about the COM obey strict triangle
inequalities) whenever the nominal one is. Ranges, against the nominal standard parameters
``phi`` of each link (``r`` = ``inertial``, ``δ = 2 sin(axis/2)·(λ_max - λ_min)`` of the
nominal ``I_c``):

* mass and each first moment: ``|phi' - phi| <= r·|phi|``;
* each inertia entry about the link origin: ``|phi' - phi| <= r·|phi| + (1 + r)·δ``.

Friction: ``fv' = fv·(1+u)``, ``fc' = fc·(1+u')`` with ``u ~ U[-friction, friction]``; the
offset and the armature (rotor inertia through the gear, a datasheet value) stay nominal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from sysid.errors import InputError, ModelError
from sysid.model.physical import pseudo_inertia
from sysid.model.robot import RobotSpec
from sysid.regressor.friction import TERM_BY_NAME, TERMS, FrictionLaw, FrictionModel
from sysid.regressor.load import NominalGravity
from sysid.regressor.regressor import Regressor

__all__ = [
    "DEFAULT_TRUTH_SEED",
    "TruthPerturbation",
    "TrueRobot",
    "draw_true_robot",
    "physically_consistent",
]

#: Truth seed used when none is given: every default recording of a robot is the same robot.
DEFAULT_TRUTH_SEED: int = 20240607


@dataclass(frozen=True)
class TruthPerturbation:
    """How far the true robot may lie from the nominal one.

    Attributes:
        inertial: relative range r of mass, first moments and inertia entries, in [0, 1).
        axis_deg: largest rotation of each body about its COM [deg], in [0, 30].
        friction: relative range of the viscous and Coulomb coefficients, in [0, 1).
    """

    inertial: float = 0.2
    axis_deg: float = 3.0
    friction: float = 0.3

    def __post_init__(self) -> None:
        for name, top in (("inertial", 1.0), ("friction", 1.0)):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0.0 <= value < top):
                raise InputError(
                    f"truth perturbation {name}: expected a fraction in [0, 1), got {value!r}; use e.g. 0.2"
                )
        if not (math.isfinite(self.axis_deg) and 0.0 <= self.axis_deg <= 30.0):
            raise InputError(f"truth perturbation axis_deg: expected 0..30 deg, got {self.axis_deg!r}; use e.g. 3")

    def as_dict(self) -> dict[str, float]:
        """JSON-friendly form."""
        return {"inertial": self.inertial, "axis_deg": self.axis_deg, "friction": self.friction}


def _phi_from_pseudo(j: np.ndarray) -> np.ndarray:
    sigma = j[:3, :3]
    inertia = np.trace(sigma) * np.eye(3) - sigma
    return np.array([j[3, 3], *j[:3, 3], inertia[0, 0], inertia[0, 1], inertia[1, 1],
                     inertia[0, 2], inertia[1, 2], inertia[2, 2]])


def physically_consistent(phi: np.ndarray, rtol: float = 1e-9) -> bool:
    """Whether one link's parameters describe a real body.

    True when the pseudo-inertia is positive definite: its smallest eigenvalue exceeds
    ``rtol`` times its largest (equivalently m > 0 and the principal moments about the COM
    satisfy strict triangle inequalities).

    Args:
        phi: (10,) standard parameters of the link (SI).
        rtol: relative eigenvalue floor.
    """
    eig = np.linalg.eigvalsh(pseudo_inertia(phi))
    return bool(eig[0] > rtol * max(eig[-1], 0.0) and eig[-1] > 0.0)


def _rotation(rng: np.random.Generator, max_angle: float) -> tuple[np.ndarray, float]:
    axis = rng.standard_normal(3)
    axis /= np.linalg.norm(axis)
    angle = float(rng.uniform(0.0, max_angle))
    return pin.exp3(axis * angle), angle


@dataclass(frozen=True, eq=False)
class TrueRobot:
    """The robot a simulation integrates.

    Attributes:
        robot: the nominal robot it perturbs.
        parameters: (p,) true standard parameters, order ``names`` (SI).
        names: the Regressor's parameter names (per link 10 inertial, per joint its friction terms:
            fv, fc by default, those of ``friction`` when given).
        offset: (n,) friction offsets [N·m] (nominal).
        armature: (n,) reflected rotor inertia [kg·m²] (nominal).
        seed: truth seed it was drawn from (None when built from parameters).
        perturbation: the ranges it was drawn with (None when built from parameters).
        gain_factor: (n,) true torque constant over the motors file's, K_true / K (None: the
            motors file is exact, the default; see :mod:`sysid.acquisition.loads`).
        payload: the load fixed to a link, already added to ``parameters`` (None: no load).
        friction: the true friction terms (None: viscous + Coulomb on every joint); it may not
            hold ``fo`` or ``Ia`` (the offset and armature above are the truth's).
        model: reduced pinocchio model with the true inertias and the armature.
    """

    robot: RobotSpec
    parameters: np.ndarray
    names: tuple[str, ...]
    offset: np.ndarray
    armature: np.ndarray
    seed: int | None = None
    perturbation: TruthPerturbation | None = None
    gain_factor: np.ndarray | None = None
    payload: object | None = None  # sysid.model.payload.Payload
    friction: FrictionModel | None = None
    model: pin.Model = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.friction is not None and any(TERM_BY_NAME[t].in_mass_matrix or t == "fo"
                                             for terms in self.friction.terms for t in terms):
            raise InputError("true friction: the offset and armature are given separately (offset=, armature=); "
                             "drop fo and Ia from the friction model")
        reg = Regressor(self.robot, self.friction)
        phi = np.array(self.parameters, dtype=float)
        if tuple(self.names) != reg.names or phi.shape != (reg.n_params,) or not np.isfinite(phi).all():
            raise InputError(
                f"true parameters: expected {reg.n_params} finite values named like Regressor(robot).names, "
                f"got shape {phi.shape}; build them with draw_true_robot"
            )
        model = self.robot.model.copy()
        for k in range(1, model.njoints):
            link_phi = phi[10 * (k - 1): 10 * k]
            if not physically_consistent(link_phi):
                raise ModelError(
                    f"true parameters of {reg.names[10 * (k - 1)].split('.')[0]}: pseudo-inertia not positive "
                    "definite; give a physically consistent body"
                )
            model.inertias[k] = pin.Inertia.FromDynamicParameters(link_phi)
        model.armature = np.array(self.armature, dtype=float)
        if self.gain_factor is not None:
            gain = np.array(self.gain_factor, dtype=float)
            if gain.shape != (self.robot.dof,) or not (np.isfinite(gain).all() and (gain > 0).all()):
                raise InputError(f"true gain factors: expected {self.robot.dof} positive values, got {gain.tolist()}")
            gain.setflags(write=False)
            object.__setattr__(self, "gain_factor", gain)
        for key, value in (("parameters", phi), ("offset", self.offset), ("armature", self.armature)):
            arr = np.array(value, dtype=float)
            arr.setflags(write=False)
            object.__setattr__(self, key, arr)
        object.__setattr__(self, "names", tuple(self.names))
        object.__setattr__(self, "model", model)

    def friction_law(self) -> FrictionLaw:
        """The true friction force law: its terms' values, the offset, and the model's shapes."""
        model = self.friction or FrictionModel.uniform(self.robot.joints)
        values = {j: {t: float(self.parameters[self.names.index(f"{j}.{t}")]) for t in terms}
                  for j, terms in zip(model.joints, model.terms)}
        for j, offset in zip(model.joints, self.offset):
            values[j]["fo"] = float(offset)
        with_offset = FrictionModel(model.joints, tuple(tuple(t for t in TERMS if t in terms or t == "fo")
                                                        for terms in model.terms),
                                    model.coulomb_eps, model.stribeck_velocity, exclusive=False)
        # load-dependent Coulomb acts on the nominal model's gravity torque, as the regressor's column
        return with_offset.law(values, NominalGravity(self.robot.model) if model.needs_gravity else None)

    @property
    def viscous(self) -> np.ndarray:
        """(n,) true viscous coefficients [N·m·s/rad] (0 where a joint has none)."""
        return self.friction_law().values.get("fv", np.zeros(self.robot.dof))

    @property
    def coulomb(self) -> np.ndarray:
        """(n,) true Coulomb levels [N·m] (0 where a joint has none)."""
        return self.friction_law().values.get("fc", np.zeros(self.robot.dof))

    def metadata(self) -> dict:
        """JSON-friendly record: the standard vector with names, nominal values and settings."""
        reg = Regressor(self.robot, self.friction)
        extra = {}  # only when set: a default recording stays byte-identical
        if self.gain_factor is not None:
            extra["torque_constant_true"] = {
                j: float(m.torque_constant * g) for j, m, g in zip(self.robot.joints, self.robot.motors,
                                                                   self.gain_factor)}
        if self.friction is not None:
            extra["friction_model"] = self.friction.to_dict()
        if self.payload is not None:
            extra["payload"] = {**self.payload.to_dict(), "phi": self.payload.phi().tolist(),
                                "note": "included in parameters (added to the link's ten)"}
        return {
            **extra,
            "seed": self.seed,
            "perturbation": None if self.perturbation is None else self.perturbation.as_dict(),
            "parameters": {"names": list(self.names), "values": self.parameters.tolist(),
                           "nominal": reg.nominal().tolist()},
            "friction_offset": dict(zip(self.robot.joints, self.offset.tolist())),
            "armature": dict(zip(self.robot.joints, self.armature.tolist())),
            "armature_note": "reflected rotor inertia N²·J_rotor, not perturbed (datasheet value)",
        }


def draw_true_robot(
    robot: RobotSpec, seed: int = DEFAULT_TRUTH_SEED, perturbation: TruthPerturbation | None = None
) -> TrueRobot:
    """Draw a physically consistent true robot near the nominal one (see module docstring).

    Args:
        robot: the nominal robot.
        seed: truth seed (non-negative int); the same seed gives the same robot.
        perturbation: ranges; the defaults are ±20 % inertial, 3° axes, ±30 % friction.

    Returns:
        The true robot.

    Raises:
        InputError: a negative or non-integer seed.
        ModelError: a nominal link whose pseudo-inertia is not positive definite.
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError(f"truth seed: expected a non-negative integer, got {seed!r}; use e.g. --truth-seed 1")
    pert = perturbation or TruthPerturbation()
    reg = Regressor(robot)
    nominal = reg.nominal()
    rng = np.random.default_rng(int(seed))
    phi = nominal.copy()
    r = pert.inertial
    for k in range(robot.dof):
        link_phi = nominal[10 * k: 10 * k + 10]
        if not physically_consistent(link_phi):
            raise ModelError(
                f"nominal {reg.names[10 * k].split('.')[0]}: pseudo-inertia not positive definite (a point or flat "
                "body); give it a mass > 0 and a 3-D inertia in the URDF"
            )
        inertia = pin.Inertia.FromDynamicParameters(link_phi)
        rot, _ = _rotation(rng, math.radians(pert.axis_deg))
        tilted = pin.Inertia(inertia.mass, inertia.lever, rot @ inertia.inertia @ rot.T)
        u = rng.uniform(-r, r, size=4)  # x, y, z stretch, then mass
        d = np.sqrt(1.0 + u)
        j = pseudo_inertia(tilted.toDynamicParameters())
        phi[10 * k: 10 * k + 10] = _phi_from_pseudo(d[:, None] * j * d[None, :])
    u_f = rng.uniform(-pert.friction, pert.friction, size=(robot.dof, 2))
    fr = nominal[reg.n_inertial:].reshape(robot.dof, 2) * (1.0 + u_f)
    phi[reg.n_inertial:] = fr.reshape(-1)
    return TrueRobot(
        robot=robot, parameters=phi, names=reg.names,
        offset=np.array([f.offset for f in robot.friction]),
        armature=np.array(robot.model.armature, dtype=float),
        seed=int(seed), perturbation=pert,
    )
