"""Excitation trajectories: the paper's Fourier series (eq. 8–10), made safe, optimised with CasADi.

``sysid excite ROBOT -o traj.csv`` is :func:`excite`; the pieces:

* :mod:`~sysid.excitation.fourier` — eq. 8–10 (:class:`FourierSeries`), the unit of Table 2;
* :mod:`~sysid.excitation.window` — quintic blends from and to rest around whole periods (:class:`Timing`);
* :mod:`~sysid.excitation.trajectory` — the series sampled into a :class:`~sysid.model.trajectory.Trajectory`;
* :mod:`~sysid.excitation.limits` — position/velocity/acceleration/torque checks (:func:`check_limits`);
* :mod:`~sysid.excitation.criteria` — condition number and D-optimality (:func:`excitation_quality`);
* :mod:`~sysid.excitation.presets` — ``paper`` (Tables 1–2) and ``random`` series;
* :mod:`~sysid.excitation.optimize` — the CasADi/IPOPT optimisation (``optimized``), with its
  callbacks in :mod:`~sysid.excitation.callbacks`;
* :mod:`~sysid.excitation.design` — preset → checked trajectory (:func:`design_excitation`);
* :mod:`~sysid.excitation.io` — ``traj.csv`` + ``traj.json``, atomically; :mod:`~sysid.excitation.plot` — the PNG.

CasADi is imported only when an optimisation runs, matplotlib only when a plot is drawn.
"""

from __future__ import annotations

from sysid.excitation.criteria import ExcitationQuality, excitation_quality, normalized_information, spectrum_criteria
from sysid.excitation.design import DEFAULT_PERIODS, DEFAULT_RATE_HZ, PRESETS, ExcitationResult, design_excitation
from sysid.excitation.excite import excite, format_summary
from sysid.excitation.fourier import FourierSeries, coefficient_vector, fourier_basis
from sysid.excitation.io import json_path_for, write_excitation
from sysid.excitation.limits import LimitReport, Violation, check_limits, nominal_torque
from sysid.excitation.callbacks import spectral_objective
from sysid.excitation.optimize import OptimizationOptions, OptimizationReport, optimize_series
from sysid.excitation.presets import (
    PAPER_A_DEG_S, PAPER_B_DEG_S, PAPER_HARMONICS, PAPER_OMEGA_F, PAPER_Q0_DEG, paper_series, random_series,
    shrink_to_limits,
)
from sysid.excitation.trajectory import build_trajectory
from sysid.excitation.window import Timing, quintic_from_rest, trajectory_basis

__all__ = [
    "DEFAULT_PERIODS", "DEFAULT_RATE_HZ", "ExcitationQuality", "ExcitationResult", "FourierSeries", "LimitReport",
    "OptimizationOptions", "OptimizationReport", "PAPER_A_DEG_S", "PAPER_B_DEG_S", "PAPER_HARMONICS",
    "PAPER_OMEGA_F", "PAPER_Q0_DEG", "PRESETS", "Timing", "Violation", "build_trajectory",
    "check_limits", "coefficient_vector", "design_excitation", "excitation_quality", "excite", "format_summary",
    "fourier_basis", "json_path_for", "nominal_torque", "normalized_information",
    "optimize_series", "paper_series", "quintic_from_rest", "random_series",
    "shrink_to_limits", "spectral_objective", "spectrum_criteria", "trajectory_basis", "write_excitation",
]
