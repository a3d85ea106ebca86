"""Admittance presets from the EveR6 paper (angles in degrees, as its tables give them).

* ``alpha``: §V-B, joint 4, θ_u = 100°, θ_l = 30°, β = 3.5, M = 0.05, B_s = 2.0, B_f = 0.5,
  no active stiffness.
* ``handshake``: Table 4, joints 1 and 4.
* ``hug``: Table 6, joints 2 and 4 (of both arms), postures of Table 5.

The paper does not give eq. 19's torque thresholds τ_min and τ_max; sysid uses 0.5 and 2.0 N·m
(a light touch and a firm push on a forearm), or the values given to :func:`preset`. Nor does
it give θ_u, θ_l for the handshake and the hug; they are the joint ranges of Table 1 there.
"""

from __future__ import annotations

from dataclasses import replace

from sysid.errors import InputError
from sysid.runtime.admittance import AdmittanceJoint

__all__ = ["PRESETS", "preset", "TABLE5_INITIAL_DEG", "TABLE5_FINAL_DEG", "TAU_MIN", "TAU_MAX"]

TAU_MIN = 0.5
TAU_MAX = 2.0

#: Table 5: joints 1-4 at the start and the end of the hug [deg].
TABLE5_INITIAL_DEG = {"joint1": 45.0, "joint2": 30.0, "joint3": -50.0, "joint4": 30.0}
TABLE5_FINAL_DEG = {"joint1": 45.0, "joint2": 20.0, "joint3": -50.0, "joint4": 80.0}

_TABLE1 = {"joint1": (-30.0, 80.0), "joint2": (0.0, 110.0), "joint4": (0.0, 110.0)}


def _alpha() -> dict[str, AdmittanceJoint]:
    return {"joint4": AdmittanceJoint("joint4", mass=0.05, b_slow=2.0, b_fast=0.5, theta0_deg=65.0,
                                      upper_deg=100.0, lower_deg=30.0, tau_min=TAU_MIN, tau_max=TAU_MAX)}


def _handshake() -> dict[str, AdmittanceJoint]:
    return {
        "joint1": AdmittanceJoint("joint1", mass=0.050, b_slow=2.0, b_fast=1.0, k_active=5.0, k_compliant=0.0,
                                  gamma_deg=5.0, theta0_deg=0.0, lower_deg=_TABLE1["joint1"][0],
                                  upper_deg=_TABLE1["joint1"][1], tau_min=TAU_MIN, tau_max=TAU_MAX),
        "joint4": AdmittanceJoint("joint4", mass=0.005, b_slow=2.0, b_fast=0.5, k_active=7.5, k_compliant=0.0,
                                  gamma_deg=5.0, theta0_deg=60.0, lower_deg=_TABLE1["joint4"][0],
                                  upper_deg=_TABLE1["joint4"][1], tau_min=TAU_MIN, tau_max=TAU_MAX),
    }


def _hug() -> dict[str, AdmittanceJoint]:
    return {
        "joint2": AdmittanceJoint("joint2", mass=0.050, b_slow=2.0, b_fast=1.0, k_active=5.0, k_compliant=0.0,
                                  gamma_deg=5.0, theta0_deg=TABLE5_INITIAL_DEG["joint2"],
                                  lower_deg=_TABLE1["joint2"][0], upper_deg=_TABLE1["joint2"][1],
                                  tau_min=TAU_MIN, tau_max=TAU_MAX),
        "joint4": AdmittanceJoint("joint4", mass=0.005, b_slow=2.0, b_fast=0.5, k_active=7.5, k_compliant=0.0,
                                  gamma_deg=10.0, theta0_deg=TABLE5_INITIAL_DEG["joint4"],
                                  lower_deg=_TABLE1["joint4"][0], upper_deg=_TABLE1["joint4"][1],
                                  tau_min=TAU_MIN, tau_max=TAU_MAX),
    }


PRESETS = {"alpha": _alpha, "handshake": _handshake, "hug": _hug}


def preset(name: str, **overrides) -> dict[str, AdmittanceJoint]:
    """The per-joint parameters of a preset (keyed joint1..joint6), with fields overridden.

    Raises:
        InputError: unknown preset.
    """
    if name not in PRESETS:
        raise InputError(f"unknown admittance preset {name!r}; choose one of {sorted(PRESETS)}")
    return {key: replace(joint, **overrides) for key, joint in PRESETS[name]().items()}
