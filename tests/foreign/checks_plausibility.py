"""Plausibility from what the user gave, checked on an arm sysid does not bundle (issue 24).

Two checks any foreign-arm test can call on a folder holding the arm's URDF and motors.yaml (as
a user copies them), each running the CLI in-process and asserting what a user must see:

* :func:`check_ma_log_refused`: a CSV log whose current is in mA, imported and fitted with
  ``--current '{joint}_cur_mA'`` and no ``--current-unit mA``, exits 2 in one line naming the
  column and "mA", and writes nothing;
* :func:`check_heavy_link_flagged`: a fit on data of the arm with one link 5× heavier than its
  nominal (its ten inertial parameters ×5, still physical) warns ``implausible:`` naming the
  link (in ``fit.warnings`` and on stderr), and ``sysid check`` of its URDF export exits 2
  naming the link, but 0 with ``--allow-implausible``.

The logs are synthetic: the nominal model's torque (or the heavier one's) along a smooth motion
inside the joint limits, so both checks take a second or two.
"""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import numpy as np

__all__ = ["check_heavy_link_flagged", "check_ma_log_refused", "sysid"]


def sysid(*argv: str | Path) -> tuple[int, str, str]:
    """``sysid ARGV`` in-process: (exit code, stdout, stderr)."""
    from sysid_cli.app import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main([str(a) for a in argv])
    return rc, out.getvalue(), err.getvalue()


def _robot(urdf: Path, motors: Path, joints: tuple[str, ...] | None):
    from sysid.model import load_robot

    return load_robot(str(urdf), motors=motors, joints=list(joints) if joints else None)


def _joint_args(joints: tuple[str, ...] | None) -> list[str]:
    return ["--joints", ",".join(joints)] if joints else []


def _error_lines(err: str) -> list[str]:
    return [line for line in err.splitlines() if line.startswith("sysid: error:")]


def check_ma_log_refused(urdf: Path, motors: Path, folder: Path, joints: tuple[str, ...] | None = None) -> str:
    """Write ``log_mA.csv`` (current in mA) and assert that import and fit refuse it as mA read as A.

    Args:
        urdf: the arm's URDF (in the user's folder).
        motors: its motors.yaml (current limits, gear ratios, torque constants).
        folder: where the log and the (refused) outputs go.
        joints: ``--joints``, or None for the arm's default set.

    Returns:
        The fit's error line.
    """
    from tests.helpers import smooth_motion

    robot = _robot(urdf, motors, joints)
    t, q, dq, ddq = smooth_motion(robot, 4.0, 0.01, seed=7)
    from sysid.regressor.regressor import Regressor

    reg = Regressor(robot)
    current_a = reg.torque(q, dq, ddq, reg.nominal()) / robot.torque_per_amp()
    header = ["time"] + [f"{j}_pos" for j in robot.joints] + [f"{j}_cur_mA" for j in robot.joints]
    rows = np.column_stack([t, q, 1e3 * current_a])
    log = folder / "log_mA.csv"
    log.write_text(",".join(header) + "\n" + "\n".join(",".join(repr(float(v)) for v in r) for r in rows) + "\n")
    flags = ["--time-col", "time", "--position", "{joint}_pos", "--current", "{joint}_cur_mA", *_joint_args(joints)]
    worst = robot.joints[int(np.argmax(np.max(np.abs(current_a), axis=0) / [m.current_limit for m in robot.motors]))]
    lines = []
    for argv, out in ((["import", log, "--robot", urdf, "--motors", motors, "-o", folder / "mA.mcap"], "mA.mcap"),
                      (["fit", urdf, log, "--motors", motors, "-o", folder / "mA_params.json"], "mA_params.json")):
        rc, stdout, err = sysid(*argv, *flags)
        errors = _error_lines(err)
        assert rc == 2 and len(errors) == 1 and "Traceback" not in err, (rc, err)
        assert "_cur_mA'" in errors[0] and "--current-unit mA" in errors[0], errors[0]
        assert not (folder / out).exists(), f"refused, yet {out} was written"
        lines.append(errors[0])
    assert any(worst in line for line in lines) or "_cur_mA'" in lines[-1]
    return lines[-1]


def check_heavy_link_flagged(urdf: Path, motors: Path, folder: Path, link_index: int = 1,
                             joints: tuple[str, ...] | None = None) -> str:
    """Fit data of the arm with one link 5× heavier, assert the warning, export, assert ``check`` fails.

    Args:
        urdf, motors: the arm's files in the user's folder.
        folder: where the recording, params.json and the export go.
        link_index: which identified link is made heavier (0-based; the upper arm by default).
        joints: ``--joints``, or None.

    Returns:
        The heavier link's name.
    """
    from sysid.dataset import write_dataset
    from sysid.regressor.regressor import Regressor
    from tests.helpers import synthetic_dataset

    robot = _robot(urdf, motors, joints)
    reg = Regressor(robot)
    link = robot.link_names[link_index]
    truth = reg.nominal().copy()
    k = reg.names.index(f"{link}.m")
    truth[k:k + 10] *= 5.0  # mass, first and second moments: the same body, five times denser
    ds = synthetic_dataset(robot, truth, seconds=20.0, seed=11, noise=0.05)
    write_dataset(ds.with_metadata(robot=robot.name), folder / "heavy.mcap")
    params = folder / "heavy_params.json"
    rc, out, err = sysid("fit", urdf, folder / "heavy.mcap", "--motors", motors, "-o", params, *_joint_args(joints))
    assert rc == 0, err
    warnings = [w for w in json.loads(params.read_text())["fit"]["warnings"] if w.startswith("implausible:")]
    assert any(f"link {link}:" in w for w in warnings), warnings
    assert f"sysid: warning: implausible: link {link}:" in err, err
    export = folder / "heavy_identified.urdf"
    rc, out, err = sysid("export", params, "--format", "urdf", "-o", export)
    assert rc == 0, err
    rc, out, err = sysid("check", export)
    errors = _error_lines(err)
    assert rc == 2 and len(errors) == 1 and f"link {link}:" in errors[0], (rc, err)
    rc, out, err = sysid("check", export, "--allow-implausible")
    assert rc == 0 and f"implausible: link {link}:" in err, (rc, err)
    return link
