"""Every plot function returns a matplotlib Figure, renders to PNG/SVG, and needs no pyplot."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from sysid.report import (BaseRow, ParameterRow, figure_png, figure_svg, plot_alpha, plot_base_parameters,
                          plot_excitation, plot_excitation_spectrum, plot_handshake, plot_handshake_phase, plot_hug,
                          plot_hug_compare, plot_observer_replay, plot_parameters, plot_phase_change, plot_residuals,
                          plot_rmse_noise, plot_torque_fit)

from tests.report.builders import JOINTS, comparison, run


def _check(fig, n_axes: int | None = None):
    from matplotlib.figure import Figure

    assert isinstance(fig, Figure)
    visible = [ax for ax in fig.axes if ax.get_visible()]
    assert visible and (n_axes is None or len(visible) >= n_axes)
    png = figure_png(fig, dpi=40)
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    return fig


@pytest.fixture(scope="module")
def designs():
    from sysid.excitation import design_excitation
    from sysid.model import load_robot

    robot = load_robot("ever6")
    return {"paper": design_excitation(robot, "paper", periods=2),
            "random": design_excitation(robot, "random", periods=2, seed=1)}


def test_excitation_figures(designs):
    trajectories = {k: d.trajectory for k, d in designs.items()}
    _check(plot_excitation(trajectories, designs["paper"].limits.limits), 12)
    series = {k: (d.timing.series_offset, d.timing.series_end) for k, d in designs.items()}
    _check(plot_excitation_spectrum(trajectories, 1.57, series, 5), 2)


def test_spectrum_of_a_sine_is_its_amplitude_at_its_frequency():
    from sysid.report import amplitude_spectrum

    t = np.arange(1000) * 0.01  # 10 s: 2 Hz has exactly 20 periods
    freq, amp = amplitude_spectrum(t, 3.0 * np.sin(2 * np.pi * 2.0 * t)[:, None])
    k = int(np.argmax(amp[:, 0]))
    assert freq[k] == pytest.approx(2.0) and amp[k, 0] == pytest.approx(3.0, rel=1e-9)


def test_identification_figures():
    train, val = comparison("train", 1), comparison("validation", 2)
    _check(plot_torque_fit(val), 6)
    _check(plot_residuals([train, val]), 6)
    _check(plot_rmse_noise([train, val]))
    rows = [ParameterRow(f"p{i}", 1.0, 1.0 + 0.1 * i, 0.7, 1.3, np.nan, 1.05, "upper" if i == 3 else "")
            for i in range(4)] + [ParameterRow("j.fv", 0.8, 0.9, 0.0, np.inf, 0.01, 0.88, "")]
    _check(plot_parameters(rows), 2)
    base = [BaseRow(f"b{i}", f"b{i} + x", 1.0 + i, 0.1, 10.0 * (i + 1), 1.0 + i + 0.05) for i in range(5)]
    _check(plot_base_parameters(base), 2)
    _check(plot_base_parameters([BaseRow("b", "b", 1.0, 0.1, 10.0, np.nan)]), 1)


def test_observer_figure():
    from sysid.dataset import Dataset

    t = np.arange(300) * 0.01
    z = np.zeros((300, 6))
    pulse = np.where((t > 1) & (t < 2), 1.0, 0.0)[:, None] * np.ones(6)
    ds = Dataset(t=t, q=z, dq=z, current=z, tau=z, names=JOINTS, tau_ext_true=pulse, tau_ext_est=0.9 * pulse,
                 metadata={"replay": {"model": "params:params.json", "observer_gain": 50.0}})
    _check(plot_observer_replay(ds), 6)


def test_interaction_figures():
    off, on = run("alpha", alpha=False), run("alpha", alpha=True)
    _check(plot_alpha(off, on), 4)
    var, fix = run("handshake", seconds=6.0), run("handshake", seconds=6.0, reference="fixed")
    _check(plot_handshake(var, 0.0, 3.0), 4)
    _check(plot_handshake(fix), 4)
    _check(plot_handshake_phase(var, 0.5, 3.0), 2)
    _check(plot_phase_change([var, fix], settle_s=0.5), 4)


def test_hug_figures():
    big, small = run("hug"), run("hug", target_width=0.3)
    _check(plot_hug(big), 4)
    fig = _check(plot_hug_compare({"0.5 m": big, "0.3 m": small}), 2)
    assert figure_svg(fig).lstrip().startswith("<?xml")


def test_the_package_needs_no_pyplot_and_imports_matplotlib_only_to_draw():
    code = ("import sys; import sysid.report as r; assert 'matplotlib' not in sys.modules, 'imported at import'\n"
            "from tests.report.builders import comparison\n"
            "r.figure_png(r.plot_rmse_noise([comparison('train', 1)]))\n"
            "assert 'matplotlib.pyplot' not in sys.modules, 'pyplot imported'\n")
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    done = subprocess.run([sys.executable, "-c", code], cwd=root, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr


def test_cutoff_scores_take_each_cutoffs_best_prior():
    from sysid.report.fig_preprocessing import cutoff_scores

    table = {"5 Hz, prior 0": 0.30, "5 Hz, prior 0.1": 0.20, "12 Hz, prior 0": 0.25, "12 Hz, prior 1": None,
             "prior 0.1": 0.1}  # the last: a fixed cut-off, no candidate
    assert cutoff_scores(table) == {5.0: 0.20, 12.0: 0.25}


def test_preprocessing_figure_marks_the_chosen_cutoff():
    from sysid.report.fig_preprocessing import plot_preprocessing

    t = np.arange(2000) * 0.01
    q = np.column_stack([np.sin(2 * np.pi * 0.5 * t), np.cos(2 * np.pi * 0.25 * t)])
    tau = q + 0.01 * np.random.default_rng(0).standard_normal(q.shape)
    fig = plot_preprocessing(t, q, tau, 12.0, {"5 Hz, prior 0": 0.3, "12 Hz, prior 0": 0.2, "20 Hz, prior 0": 0.25})
    spectra, scores = fig.axes
    assert [round(line.get_xdata()[0], 6) for line in spectra.lines[2:]] == [5.0, 20.0, 12.0]  # dotted, dotted, chosen
    chosen = scores.lines[-1]
    assert list(chosen.get_xdata()) == [12.0] and list(chosen.get_ydata()) == [0.2]
    assert len(plot_preprocessing(t, q, tau, None, None).axes) == 1  # no candidates: the spectra alone
    assert scores.get_ylabel() == "cross-validated RMSE [N·m]"
    relative = plot_preprocessing(t, q, tau, 12.0, {"5 Hz, prior 1": 0.3, "12 Hz, prior 1": 0.2}, "relative error")
    assert relative.axes[1].get_ylabel() == "relative error"  # the entropic choice's scores say what they are
    assert figure_png(fig)[:8] == b"\x89PNG\r\n\x1a\n"
