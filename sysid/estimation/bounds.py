"""Bounds of the standard parameters for the QP of eq. 7.

The paper bounds every parameter around values from CAD and weighed links. CAD values of real
arms are not within 30 % (37 of 72 parameters of a real arm ended at such a bound), so
sysid's default is ``--bounds none`` (:func:`physical_bounds`): friction and armature
non-negative, everything else free, physical consistency from ``--consistency lmi`` and CAD
knowledge entering as a prior (:func:`prior_sigma`). A box on request (``--bounds 30%``) is, for
a fraction f and a link of nominal mass m, first moment m·c and inertia I (about the link origin):

* mass: ``m (1 ± f)``;
* first moments: ``v ± f · max(|v|, m · r)``, r the link's radius of gyration about its origin
  (so a first moment that is nominally zero may still move by a physical amount);
* inertia entries: ``v ± f · max(|v|, max diag I)``;
* friction and motor terms: the rules of their entry in the friction table
  (:data:`sysid.regressor.friction.FRICTION_TERMS`): viscous, Coulomb, Stribeck, the
  asymmetric Coulomb levels and the load-dependent Coulomb coefficient ``[0, ∞)`` (non-negative, as friction dissipates); torque offset
  free; armature ``Ia (1 ± f)`` around the motors file's value.

A bounds file (YAML or JSON) overrides any of these: ``{NAME_OR_GLOB: [lower, upper]}``,
with ``null`` for an infinite side, e.g. ``{"r_link3.m": [0.8, 1.2], "*.fc": [0, 3]}``.
"""

from __future__ import annotations

import fnmatch
import functools
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from sysid import yaml12
from sysid.errors import FileFormatError, InputError
from sysid.regressor.friction import TERM_BY_NAME
from sysid.paths import read_input_text

__all__ = ["Bounds", "default_bounds", "physical_bounds", "prior_sigma", "parameter_kind", "parse_fraction",
           "apply_bounds_file"]


def parameter_kind(name: str) -> str:
    """``mass``, ``first_moment``, ``inertia``, ``fv``, ``fc``, ``fo`` or ``Ia`` from a parameter name."""
    suffix = name.rsplit(".", 1)[-1]
    if suffix == "m":
        return "mass"
    if suffix in ("mx", "my", "mz"):
        return "first_moment"
    if suffix.startswith("I") and suffix != "Ia":
        return "inertia"
    return suffix


@dataclass(frozen=True)
class Bounds:
    """Lower and upper bounds of the p standard parameters (SI units; ±inf allowed).

    Attributes:
        names: parameter names.
        lower: (p,) lower bounds.
        upper: (p,) upper bounds.
        description: how they were made (recorded in params.json).
    """

    names: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    description: str = ""

    def __post_init__(self) -> None:
        p = len(self.names)
        if np.shape(self.lower) != (p,) or np.shape(self.upper) != (p,):
            raise InputError(f"bounds must have shape ({p},)")
        bad = np.flatnonzero(~(np.asarray(self.lower) <= np.asarray(self.upper)))
        if bad.size:
            i = int(bad[0])
            raise InputError(
                f"contradictory bounds for {self.names[i]}: lower {self.lower[i]:g} > upper {self.upper[i]:g}; "
                "fix the bounds file or widen --bounds"
            )

    def at_bounds(self, phi: np.ndarray, rel_tol: float = 1e-6) -> list[str]:
        """Names of the parameters of phi that sit on a finite bound (within rel_tol of its width)."""
        width = np.where(np.isfinite(self.upper - self.lower), self.upper - self.lower, np.abs(phi) + 1.0)
        tol = rel_tol * np.maximum(width, 1e-12)
        hit = (np.isfinite(self.lower) & (phi <= self.lower + tol)) | (np.isfinite(self.upper) & (phi >= self.upper - tol))
        return [n for n, h in zip(self.names, hit) if h]

    def to_dict(self) -> dict:
        """JSON-friendly description."""
        return {"description": self.description}


def parse_fraction(text: str | float) -> float:
    """``"30%"`` or ``0.3`` -> 0.3.

    Raises:
        InputError: not a percentage or fraction in (0, 10].
    """
    try:
        value = float(str(text).strip().rstrip("%")) / (100.0 if str(text).strip().endswith("%") else 1.0)
    except ValueError:
        raise InputError(f"--bounds {text!r}: expected a percentage like 30% or a bounds file") from None
    if not (0.0 < value <= 10.0):
        raise InputError(f"--bounds {text!r}: the fraction must be in (0, 1000%]")
    return value


def default_bounds(names: tuple[str, ...], nominal: np.ndarray, fraction: float = 0.3) -> Bounds:
    """The documented default bounds around the nominal parameters (see the module docstring)."""
    nominal = np.asarray(nominal, dtype=float)
    lower = np.full(len(names), -np.inf)
    upper = np.full(len(names), np.inf)
    links: dict[str, dict[str, float]] = {}
    for name, value in zip(names, nominal):
        link, _, suffix = name.rpartition(".")
        links.setdefault(link, {})[suffix] = value
    for i, (name, value) in enumerate(zip(names, nominal)):
        kind = parameter_kind(name)
        link = links[name.rpartition(".")[0]]
        if kind == "mass":
            lower[i], upper[i] = value * (1 - fraction), value * (1 + fraction)
        elif kind == "first_moment":
            mass = max(link["m"], 1e-9)
            gyration = math.sqrt(max(link["Ixx"] + link["Iyy"] + link["Izz"], 0.0) / (2.0 * mass))
            half = fraction * max(abs(value), mass * gyration)
            lower[i], upper[i] = value - half, value + half
        elif kind == "inertia":
            half = fraction * max(abs(value), link["Ixx"], link["Iyy"], link["Izz"])
            lower[i], upper[i] = value - half, value + half
        elif kind in TERM_BY_NAME:  # friction/motor terms: the table's sign and box rules
            term = TERM_BY_NAME[kind]
            if term.box_relative:
                lower[i], upper[i] = value * (1 - fraction), value * (1 + fraction)
            elif term.nonnegative:
                lower[i] = 0.0
    return Bounds(tuple(names), lower, upper, f"default: {fraction:.0%} around nominal (see sysid.estimation.bounds)")


def physical_bounds(names: tuple[str, ...]) -> Bounds:
    """No box: viscous, Coulomb (and every other dissipative friction term) and armature >= 0, the rest free."""
    lower = np.array([TERM_BY_NAME[k].lower_bound() if (k := parameter_kind(n)) in TERM_BY_NAME else -np.inf
                      for n in names])
    return Bounds(tuple(names), lower, np.full(len(names), np.inf),
                  "none: friction and armature >= 0, inertial parameters free (consistency from --consistency lmi)")


def prior_sigma(names: tuple[str, ...], nominal: np.ndarray) -> np.ndarray:
    """(p,) the scale σ of the prior toward nominal (:func:`_prior_sigma`, computed once per model:
    cross-validation asks for it per fold)."""
    nominal = np.ascontiguousarray(nominal, dtype=float)
    return _prior_sigma(tuple(names), nominal.tobytes()).copy()


@functools.lru_cache(maxsize=64)
def _prior_sigma(names: tuple[str, ...], raw: bytes) -> np.ndarray:
    """(p,) the scale σ of the prior toward nominal, in each parameter's unit; inf: no prior.

    Inertial parameters get the half-width of a 100 % box (:func:`default_bounds` with f = 1:
    the link's mass, its mass times its radius of gyration, its largest principal inertia), so
    "a move of 1 σ" reads "as large as the parameter's own physical size". Friction, offset and
    armature get a prior only where the motors file gives a non-zero nominal (σ = |nominal|):
    an unknown value is identified, never pulled to zero.
    """
    nominal = np.frombuffer(raw, dtype=float)
    box = default_bounds(names, nominal, 1.0)
    half = 0.5 * (box.upper - box.lower)
    sigma = np.full(len(names), np.inf)
    for i, name in enumerate(names):
        kind = parameter_kind(name)
        if kind in ("mass", "first_moment", "inertia"):
            sigma[i] = half[i] if np.isfinite(half[i]) and half[i] > 0 else np.inf
        elif nominal[i] != 0.0:
            sigma[i] = abs(nominal[i])
    return sigma


def apply_bounds_file(bounds: Bounds, path: str | Path) -> Bounds:
    """Override bounds from a YAML/JSON file of ``{NAME_OR_GLOB: [lower, upper]}``.

    Raises:
        FileFormatError: missing or malformed file, a pattern matching no parameter, bad values.
    """
    path = Path(path)
    if not path.is_file():
        raise FileFormatError(f"{path}: bounds file not found")
    text = read_input_text(path, what="bounds file")  # a regular file within the size limit
    try:
        data = json.loads(text) if path.suffix == ".json" else yaml12.safe_load(text)
    except (json.JSONDecodeError, yaml.YAMLError) as exc:
        raise FileFormatError(f"{path}: cannot parse the bounds file ({type(exc).__name__}); fix its syntax") from None
    if not isinstance(data, dict):
        raise FileFormatError(f"{path}: expected a mapping NAME: [lower, upper]")
    lower, upper = bounds.lower.copy(), bounds.upper.copy()
    for pattern, pair in data.items():
        hits = [i for i, n in enumerate(bounds.names) if fnmatch.fnmatchcase(n, str(pattern))]
        if not hits:
            raise FileFormatError(f"{path}: {pattern!r} matches no parameter; names look like {bounds.names[0]!r}")
        if not (isinstance(pair, (list, tuple)) and len(pair) == 2):
            raise FileFormatError(f"{path}: {pattern!r} must map to [lower, upper], got {pair!r}")
        try:
            lo = -np.inf if pair[0] is None else float(pair[0])
            hi = np.inf if pair[1] is None else float(pair[1])
        except (TypeError, ValueError):
            raise FileFormatError(f"{path}: {pattern!r} must map to two numbers [lower, upper] (null: none), got "
                                  f"{pair!r}") from None
        if np.isnan(lo) or np.isnan(hi):
            raise FileFormatError(f"{path}: {pattern!r} has a NaN bound {pair!r}; give numbers, or null for none")
        if lo > hi:
            raise FileFormatError(f"{path}: contradictory bounds for {pattern!r}: lower {lo:g} > upper {hi:g}")
        lower[hits], upper[hits] = lo, hi
    return Bounds(bounds.names, lower, upper, f"{bounds.description}; overridden by {path.name}")
