"""The closed-loop replay (sysid.pipeline.closed_loop): the recorder's loop, rebuilt from a log."""

from __future__ import annotations

import numpy as np
import pytest

from sysid.errors import InputError
from sysid.pipeline.closed_loop import loop_of, model_of, parse_controller_gains, simulate_run
from sysid.regressor import Regressor
from tests.pipeline.closed_loop_data import record, truth_of


@pytest.fixture(scope="module")
def recorded(ever6, tmp_path_factory):
    path = record(ever6, tmp_path_factory.mktemp("loop") / "run.mcap", seconds=4.0)
    from sysid.dataset import read_dataset

    return path, read_dataset(path)


def test_replay_with_the_true_parameters_reproduces_the_recording(ever6, recorded):
    path, ds = recorded
    reg = Regressor(ever6)
    loop = loop_of(ds.metadata, 0.01, None, str(path), "idim-iv")
    assert loop.source == "recorded" and loop.driver_rate == pytest.approx(200.0)
    q, dq = simulate_run(reg, truth_of(path, reg.names), ds.t, ds.q_ref, ds.dq_ref, loop)
    # the reference is re-interpolated from its 100 Hz samples (ddq by central differences), the
    # rest is the recorder's loop: the motions agree to a small fraction of the tracking error
    tracking = np.abs(ds.q_ref - ds.q).max()
    assert np.abs(q - ds.q).max() < 0.05 * tracking
    assert np.abs(dq - ds.dq).max() < 0.05 * np.abs(ds.dq).max()


def test_model_of_keeps_the_parameters_of_a_consistent_fit(ever6):
    reg = Regressor(ever6)
    phi = reg.nominal()
    model = model_of(reg, phi)
    np.testing.assert_array_equal(model.parameters, phi)  # the default terms: same names, same order
    np.testing.assert_array_equal(model.armature, reg.armature_known())


def test_a_log_without_a_controller_needs_the_gains(ever6):
    with pytest.raises(InputError, match="--controller-gains"):
        loop_of({"robot": "x"}, 0.001, None, "log.csv", "didim")
    loop = loop_of({}, 0.001, parse_controller_gains("400,20", tuple(ever6.joints)), "log.csv", "didim")
    assert loop.source == "given" and loop.driver_rate == pytest.approx(1000.0)
    np.testing.assert_array_equal(loop.gains.kp, np.full(ever6.dof, 400.0))


@pytest.mark.parametrize("text, fragment", [("400", "KP,KD"), ("bandwidth=0", "bandwidth"),
                                            ("nojoint=1,2", "not an identified joint"), ("-1,2", ">= 0")])
def test_bad_controller_gains_say_what_to_give(ever6, text, fragment):
    with pytest.raises(InputError, match=fragment):
        parse_controller_gains(text, tuple(ever6.joints))


def test_a_replay_that_diverges_is_a_solver_error(ever6, recorded, monkeypatch):
    from types import SimpleNamespace

    import sysid.pipeline.closed_loop as closed_loop
    from sysid.errors import SolverError

    path, ds = recorded
    reg = Regressor(ever6)
    loop = loop_of(ds.metadata, 0.01, None, str(path), "idim-iv")

    def blown_up(plant, reference, settings, block_samples):  # what an unstable loop's RK4 returns
        q = np.full((len(ds.t), ever6.dof), np.nan)
        yield SimpleNamespace(q=q, dq=q)

    monkeypatch.setattr(closed_loop, "iter_simulation", blown_up)
    with pytest.raises(SolverError, match="diverged at t = 0 s"):
        simulate_run(reg, reg.nominal(), ds.t, ds.q_ref, ds.dq_ref, loop)
