"""Report: figures of every stage (matplotlib Figures) and the self-contained HTML report.

* :mod:`~sysid.report.report` — :func:`build_report` / :func:`write_report` (HTML, optional PDF);
* :mod:`~sysid.report.sections`, :mod:`~sysid.report.sections_fit`, :mod:`~sysid.report.sections_runtime` — the
  report's sections; :mod:`~sysid.render.html` — the page;
* :mod:`~sysid.report.inputs` — what a run folder holds, found by content;
* :mod:`~sysid.report.analysis` — measured against estimated torque, parameter tables;
* figures, one topic per module, each function returning a :class:`matplotlib.figure.Figure`:
  :mod:`~sysid.report.fig_excitation`, :mod:`~sysid.report.fig_fit`,
  :mod:`~sysid.scenarios.fig_interaction` (Fig. 9, 11-16), :mod:`~sysid.scenarios.fig_hug` (Fig. 18-20),
  :mod:`~sysid.report.fig_runtime` (observer replay, seed 001's reach);
* :mod:`~sysid.report.scenario_runs` — a scenario run from memory or from its files.

matplotlib is imported only inside the figure functions and the writers; figures are made
without pyplot and rendered with the Agg canvas by the writer, so importing this package
selects no backend and a notebook shows the figures inline.
"""

from __future__ import annotations

from sysid.report.analysis import (BaseRow, FittedModel, ParameterRow, TorqueComparison, base_rows, compare_torque,
                                   fitted_model, parameter_rows, true_parameters)
from sysid.render.fig_common import figure_png, figure_svg
from sysid.report.fig_excitation import amplitude_spectrum, plot_excitation, plot_excitation_spectrum
from sysid.report.fig_fit import plot_base_parameters, plot_parameters, plot_residuals, plot_rmse_noise, plot_torque_fit
from sysid.scenarios.fig_hug import hand_paths, plot_hug, plot_hug_compare
from sysid.scenarios.fig_interaction import plot_alpha, plot_handshake, plot_handshake_phase, plot_phase_change
from sysid.report.fig_runtime import plot_observer_replay, plot_reach
from sysid.report.inputs import ExcitationFile, RecordingFile, RunInputs, collect_run
from sysid.progress import StageProgress, StageTiming
from sysid.report.report import FIGURE_IDS, Report, ReportWritten, build_report, write_pdf, write_report
from sysid.report.scenario_runs import (CHATTER_LIMIT_DEG_S, ScenarioRun, admittance_csv_path, chatter,
                                        load_scenario_run, scenario_key, scenario_run_from_result,
                                        write_admittance_csv)

__all__ = [
    "BaseRow", "CHATTER_LIMIT_DEG_S", "ExcitationFile", "FIGURE_IDS", "FittedModel",
    "ParameterRow", "RecordingFile", "Report", "ReportWritten", "RunInputs", "ScenarioRun",
    "StageProgress", "StageTiming", "TorqueComparison", "admittance_csv_path", "amplitude_spectrum", "base_rows", "build_report",
    "chatter", "collect_run", "compare_torque", "figure_png", "figure_svg", "fitted_model", "hand_paths", "load_scenario_run",
    "parameter_rows", "plot_alpha", "plot_base_parameters", "plot_excitation", "plot_excitation_spectrum",
    "plot_handshake", "plot_handshake_phase", "plot_hug", "plot_hug_compare", "plot_observer_replay",
    "plot_parameters", "plot_phase_change", "plot_reach", "plot_residuals", "plot_rmse_noise", "plot_torque_fit",
    "scenario_key", "scenario_run_from_result", "true_parameters", "write_admittance_csv", "write_pdf", "write_report",
]
