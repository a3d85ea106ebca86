"""What the simulated robot carries and how its drives really convert current: payload and true K.

Two departures of the simulated robot from its model, both off by default (a default recording
is byte-identical to one made before they existed):

* **True torque constants.** Data sheets are off by 10–20 %; :func:`draw_gain_factors` draws
  per joint ``K_true / K = 1 + u``, ``u ~ U[-spread, spread]`` from the truth seed (its own
  stream, so the drawn robot does not change). The plant then measures
  ``I = τ_motor / (N·K_true)`` while the log's torque stays ``N·K·I`` with the motors file's K:
  the logged torque is off by ``1 / (1 + u)``, as on a real robot.
* **A payload.** :func:`with_load` adds a known rigid load's ten parameters to the link it is
  fixed to (``sysid record --payload MASS@LINK[:COM]``).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from sysid.acquisition.truth import TrueRobot
from sysid.errors import InputError
from sysid.model.payload import Payload
from sysid.model.robot import RobotSpec

__all__ = ["DEFAULT_GAIN_SPREAD", "draw_gain_factors", "with_load"]

#: Relative range of the true torque constants with ``--true-gains`` and no value (±15 %).
DEFAULT_GAIN_SPREAD: float = 0.15


def draw_gain_factors(robot: RobotSpec, seed: int, spread: float = DEFAULT_GAIN_SPREAD) -> np.ndarray:
    """(n,) factors K_true / K, uniform in [1 - spread, 1 + spread], seeded.

    Raises:
        InputError: spread outside [0, 0.5].
    """
    if not (math.isfinite(spread) and 0.0 <= spread <= 0.5):
        raise InputError(f"--true-gains: expected a fraction in [0, 0.5], got {spread!r}; use e.g. 0.15")
    rng = np.random.default_rng([int(seed), 0x6B])  # own stream: the truth's draws are unchanged
    return 1.0 + rng.uniform(-spread, spread, robot.dof)


def with_load(truth: TrueRobot, payload: Payload | None = None, gain_factor: np.ndarray | None = None) -> TrueRobot:
    """The true robot carrying ``payload`` and with drives of true gains ``gain_factor``.

    Raises:
        InputError: the payload's link is not the child link of an identified joint.
    """
    phi = np.array(truth.parameters, dtype=float)
    if payload is not None:
        links = truth.robot.link_names
        if payload.link not in links:
            raise InputError(f"--payload {payload.mass:g}@{payload.link}: not a link of an identified joint; "
                             f"choose one of {list(links)}")
        k = links.index(payload.link)
        phi[10 * k:10 * k + 10] += payload.phi()
    return replace(truth, parameters=phi, payload=payload if payload is not None else truth.payload,
                   gain_factor=gain_factor if gain_factor is not None else truth.gain_factor)
