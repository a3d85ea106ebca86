"""Is a joint's residual the sensor's noise, or the model's error? The fit's ``poor-fit`` warning.

A residual at the noise floor is the best any model can do; judging it against the torque's
spread instead (how much of the variance the model explains) calls a perfect fit of a joint
that barely moves "poor" — a simulated Panda's wrist at 0.0029 N·m from the noise-free torque
was "29 % explained". So the warning compares the residual with an estimate of the noise floor
taken from the same sums the fit solves:

* the filter the fit applies to the torque keeps a known fraction ``k`` of white noise's
  variance (:func:`sysid.signals.filtering.noise_pass_fraction`) and nothing of the motion's
  band removes, so the raw residual's mean square minus the filtered residual's is the removed
  noise, ``(1 − k) σ²``: ``σ̂² = (RMSE_raw² − RMSE_filtered²) / (1 − k)``;
* the model's own error is what the raw residual holds beyond it, ``e² = RMSE_raw² − σ̂²``, and the
  torque the model can explain is the spread beyond it, ``s² = std² − σ̂²``.

A joint is a ``poor-fit`` when its model error is above half its noise floor (the residual at
least 12 % over the floor: below that the residual *is* the floor) and the model explains less
than 8/9 of the torque above the noise (``s < 3 e``, the old rule's ratio, now on the
explainable part). Without a filtered torque (``--torque-filter none``) nothing separates the
noise, and the spread alone is the reference, as the warning then says.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["ERROR_OVER_FLOOR", "EXPLAINED_RATIO", "noise_floor_estimate", "poor_fit_warnings"]

#: A model error below this fraction of the noise floor is no error: the residual is the floor.
ERROR_OVER_FLOOR = 0.5
#: The explainable spread must be at least this many model errors (8/9 of its variance explained).
EXPLAINED_RATIO = 3.0


def noise_floor_estimate(ne, phi: np.ndarray, noise_kept: float | None) -> np.ndarray | None:
    """(n,) the per-joint torque noise floor σ̂ [N·m] of the fit's data, None when it cannot be told.

    Args:
        ne: the fit's :class:`sysid.regressor.NormalEquations` (raw and filtered sums).
        phi: (p,) the identified parameters.
        noise_kept: the fraction of white noise's variance the torque filter keeps (in (0, 1)),
            or None (the torque was not filtered).
    """
    if noise_kept is None or not 0.0 < noise_kept < 1.0 or ne.n_samples == 0:
        return None
    raw = ne.ssr(phi, raw=True) / ne.n_samples
    filtered = ne.ssr(phi, raw=False) / ne.n_samples
    return np.sqrt(np.maximum(raw - filtered, 0.0) / (1.0 - noise_kept))


def poor_fit_warnings(joints: Sequence[str], rmse: np.ndarray, spread: np.ndarray,
                      floor: np.ndarray | None) -> list[str]:
    """One ``poor-fit`` warning per joint whose residual is the model's error, not the noise.

    Args:
        joints: (n,) names; rmse: (n,) raw-torque RMSE [N·m]; spread: (n,) raw torque std [N·m];
        floor: (n,) noise floor estimate [N·m] (:func:`noise_floor_estimate`), or None.
    """
    out = []
    for j, joint in enumerate(joints):
        res, std = float(rmse[j]), float(spread[j])
        if floor is None:
            if std < EXPLAINED_RATIO * res:
                explained = max(0.0, 1.0 - (res / max(std, 1e-300)) ** 2)
                out.append(f"poor-fit: the model explains {100 * explained:.0f} % of joint {joint}'s torque variance "
                           f"(residual {res:.3g} N·m against a spread of {std:.3g} N·m; the torque is not filtered, "
                           "so no noise floor is estimated): what it lacks (friction terms, a cut-off that removes "
                           "its motion, sensor noise) dominates; see the data diagnostics and compare --cutoff / "
                           "--friction")
            continue
        sigma = float(floor[j])
        error = float(np.sqrt(max(res**2 - sigma**2, 0.0)))
        signal = float(np.sqrt(max(std**2 - sigma**2, 0.0)))
        if error > ERROR_OVER_FLOOR * sigma and signal < EXPLAINED_RATIO * error:
            explained = max(0.0, 1.0 - (error / max(signal, 1e-300)) ** 2)
            out.append(f"poor-fit: joint {joint}'s residual {res:.3g} N·m is {error:.3g} N·m of model error above its "
                       f"noise floor estimate {sigma:.3g} N·m, and the model explains {100 * explained:.0f} % of "
                       "the torque above the noise: what it lacks (friction terms, a cut-off that removes its "
                       "motion) dominates; see the data diagnostics and compare --cutoff / --friction")
    return out
