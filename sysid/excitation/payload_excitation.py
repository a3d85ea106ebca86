"""``sysid excite --payload LINK``: a short excitation of the joints that carry a payload.

Only the payload's ten parameters are unknown (the arm is known from its own fit), so the
trajectory moves only the *wrist*: the last :data:`WRIST_JOINTS` identified joints on the
chain from the base to the payload's link; the others hold the centre of their range. Among
``candidates`` seeded random series (:func:`sysid.excitation.presets.random_series`, scaled
into every limit) the one whose payload columns — the ten regressor columns of the link,
each normalised to unit norm — have the smallest condition number is kept.
"""

from __future__ import annotations

import math

import numpy as np

from sysid.errors import InputError
from sysid.excitation.criteria import excitation_quality
from sysid.excitation.design import DEFAULT_RATE_HZ, ExcitationResult
from sysid.excitation.fourier import FourierSeries
from sysid.excitation.presets import DEFAULT_HARMONICS, random_series, shrink_to_limits
from sysid.excitation.window import Timing
from sysid.model.robot import RobotSpec
from sysid.regressor.regressor import Regressor

__all__ = ["PAYLOAD_OMEGA_F", "WRIST_JOINTS", "PayloadExcitation", "design_payload_excitation", "excite_payload", "payload_condition", "wrist_joints"]

#: Joints moved for a payload: the last three of its chain (a spherical wrist's).
WRIST_JOINTS: int = 3
#: Default fundamental [rad/s]: two periods between the rest windows make a ~10 s log.
PAYLOAD_OMEGA_F: float = 1.9
#: Samples per period at which candidates are scored (the condition number converges well below).
_SCORE_SAMPLES: int = 200


def wrist_joints(robot: RobotSpec, link: str) -> tuple[str, ...]:
    """The identified joints that move a payload on ``link``: the last WRIST_JOINTS of its chain.

    Raises:
        InputError: ``link`` is not the child link of an identified joint.
    """
    links = robot.link_names
    if link not in links:
        raise InputError(f"--payload {link}: not a link of an identified joint; choose one of {list(links)}")
    model = robot.model
    joint_id = links.index(link) + 1  # reduced model: joint k+1 carries link k
    chain = []
    while joint_id > 0:
        chain.append(joint_id)
        joint_id = model.parents[joint_id]
    chain = sorted(chain)[-WRIST_JOINTS:]
    return tuple(robot.joints[j - 1] for j in chain)


def payload_condition(regressor: Regressor, link: str, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> float:
    """Condition number of the link's ten regressor columns over samples (N, n) (columns normalised)."""
    k = regressor.robot.link_names.index(link)
    y = regressor.matrix(q, dq, ddq)[:, :, 10 * k:10 * k + 10].reshape(-1, 10)
    norms = np.linalg.norm(y, axis=0)
    if np.any(norms == 0):
        return math.inf
    s = np.linalg.svd(y / norms, compute_uv=False)
    return float(s[0] / s[-1]) if s[-1] > 0 else math.inf


class PayloadExcitation:
    """A payload excitation: the design (written like any excitation) and its payload figures.

    Attributes:
        result: the excitation (preset ``random``, the moving joints' series).
        link: the payload's link; moving: the joints that move.
        condition_number: of the payload's ten normalised columns on the trajectory.
        candidates: (seed, condition number) of every candidate tried.
    """

    def __init__(self, result: ExcitationResult, link: str, moving: tuple[str, ...], condition_number: float,
                 candidates: list[tuple[int, float]]) -> None:
        self.result, self.link, self.moving = result, link, moving
        self.condition_number, self.candidates = condition_number, candidates

    def summary(self) -> dict:
        """The ``--json`` figures: the excitation's, plus a ``payload`` block."""
        return {**self.result.summary(), "payload": {
            "link": self.link, "moving_joints": list(self.moving), "condition_number": self.condition_number,
            "candidates": [{"seed": s, "condition_number": c} for s, c in self.candidates]}}


def design_payload_excitation(robot: RobotSpec, link: str, *, periods: int = 2, rate: float = DEFAULT_RATE_HZ,
                              harmonics: int | None = None, omega_f: float | None = None,
                              window_s: float | None = None, seed: int = 0, candidates: int = 8) -> PayloadExcitation:
    """Design the short wrist excitation of a payload on ``link`` (see module docstring).

    Raises:
        InputError: unknown link, or ``candidates`` < 1.
    """
    if int(candidates) != candidates or candidates < 1:
        raise InputError(f"payload excitation: candidates must be a whole number >= 1, got {candidates!r}")
    moving = wrist_joints(robot, link)
    mask = np.array([j in moving for j in robot.joints])
    n_h = DEFAULT_HARMONICS if harmonics is None else int(harmonics)
    w_f = PAYLOAD_OMEGA_F if omega_f is None else float(omega_f)
    timing = Timing(w_f, periods, window_s, rate)
    regressor = Regressor(robot)
    best, tried = None, []
    for k in range(int(candidates)):
        full = random_series(robot, n_h, w_f, seed + k)
        series = FourierSeries(w_f, full.a * mask[:, None], full.b * mask[:, None], full.q0)
        series, trajectory, report, _ = shrink_to_limits(robot, series, timing, regressor)
        step = max(1, trajectory.n_samples // (_SCORE_SAMPLES * periods))
        cond = payload_condition(regressor, link, trajectory.q[::step], trajectory.dq[::step], trajectory.ddq[::step])
        tried.append((seed + k, cond))
        if best is None or cond < best[0]:
            best = (cond, seed + k, series, trajectory, report)
    cond, chosen, series, trajectory, report = best
    from sysid.regressor.base import base_parameters

    quality = excitation_quality(regressor, base_parameters(regressor), trajectory)
    result = ExcitationResult(robot.name, robot.source, "random", chosen, series, timing, trajectory, report, quality)
    return PayloadExcitation(result, link, moving, cond, tried)


def excite_payload(robot: RobotSpec, link: str, output, *, force: bool = False, **options) -> PayloadExcitation:
    """Design (:func:`design_payload_excitation`) and write the CSV + JSON like ``sysid excite``.

    Raises:
        LimitViolationError: a limit is violated and ``force`` is False (nothing written).
    """
    from sysid.excitation.io import write_excitation

    design = design_payload_excitation(robot, link, **options)
    write_excitation(design.result, output, force=force)
    return design
