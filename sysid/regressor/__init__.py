"""The linear-in-parameters dynamics: regressor, friction terms, base parameters, and the identified values of
those parameters (:class:`IdentifiedModel`, params.json)."""

from __future__ import annotations

from sysid.regressor.base import BaseParameters, base_parameters, random_states
from sysid.regressor.inspect import format_inspection, inspect_robot
from sysid.regressor.friction import DEFAULT_COULOMB_EPS, DEFAULT_TERMS, TERMS, FrictionModel, coulomb_shape
from sysid.regressor.identified import IdentifiedModel
from sysid.regressor.regressor import INERTIAL_NAMES, Regressor

__all__ = [
    "BaseParameters", "DEFAULT_COULOMB_EPS", "DEFAULT_TERMS", "FrictionModel", "INERTIAL_NAMES", "IdentifiedModel",
    "Regressor", "TERMS", "base_parameters", "coulomb_shape", "format_inspection", "inspect_robot",
    "random_states",
]
