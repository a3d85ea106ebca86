"""Identification: bounds, the bounded QP (eq. 7), physical consistency, uncertainty, the fit."""

from __future__ import annotations

from sysid.estimation.accumulate import (check_dataset, chunk_normal_equations, dataset_normal_equations,
                                         stderr_progress, uniform_dt)
from sysid.estimation.bounds import (Bounds, apply_bounds_file, default_bounds, parameter_kind, parse_fraction,
                                     physical_bounds, prior_sigma)
from sysid.estimation.consistency import LinkConsistency, link_consistency, pseudo_inertia, solve_lmi
from sysid.estimation.fit import FitOptions, FitResult, Metrics, fit_normal_equations, metrics_of
from sysid.estimation.pipeline import FitSettings, expand_inputs, identify, sha256_of
from sysid.estimation.identified import identified_model
from sysid.estimation.qp import SOLVERS, QPProblem, QPSolution, solve_bvls, solve_qp

__all__ = [
    "Bounds", "FitOptions", "FitSettings", "FitResult", "LinkConsistency", "Metrics", "QPProblem", "QPSolution", "SOLVERS",
    "apply_bounds_file", "check_dataset", "chunk_normal_equations", "dataset_normal_equations",
    "default_bounds", "physical_bounds", "prior_sigma", "expand_inputs", "fit_normal_equations", "identified_model", "identify", "link_consistency", "metrics_of", "parameter_kind",
    "parse_fraction", "pseudo_inertia", "sha256_of", "solve_bvls", "solve_lmi", "solve_qp", "stderr_progress", "uniform_dt",
]
