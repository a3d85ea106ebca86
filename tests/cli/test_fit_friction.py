"""`sysid fit --friction auto` and the new friction terms through fit and export (command line)."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET

import pytest

from sysid.dataset import write_dataset
from sysid.model import load_robot
from sysid.regressor import Regressor

from tests.helpers import consistent_truth, run_cli, synthetic_dataset


@pytest.fixture(scope="module")
def recordings(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fit_friction")
    robot = load_robot("ever6")
    truth = consistent_truth(Regressor(robot), seed=31)
    write_dataset(synthetic_dataset(robot, truth, seconds=20.0, seed=32), folder / "train.mcap")
    write_dataset(synthetic_dataset(robot, truth, seconds=10.0, seed=33), folder / "val.mcap")
    return folder


def test_auto_says_what_it_chose_and_why(recordings, tmp_path, capsys):
    from sysid_cli.app import main

    out = tmp_path / "params.json"
    code = main(["fit", "ever6", str(recordings / "train.mcap"), "--validate", str(recordings / "val.mcap"),
                 "-o", str(out), "--friction", "auto", "--cutoff", "rate", "--prior", "0"])
    assert code == 0
    assert "friction chosen by cross-validation" in capsys.readouterr().err
    params = json.loads(out.read_text())
    choice = params["fit"]["selection"]["friction"]
    joints = params["joints"]
    assert set(choice["chosen"]) == set(joints) and choice["folds"] >= 2 and choice["reason"]
    assert set(choice["scores_rmse_Nm"][joints[0]]) >= {"viscous,coulomb", "viscous,coulomb,stribeck"}
    # the file's friction model is the chosen one, parameter names follow it
    for joint in joints:
        terms = params["friction_model"]["terms"][joint]
        assert ",".join(dict.fromkeys({"fv": "viscous", "fc": "coulomb", "fo": "offset", "fs": "stribeck",
                                       "fcp": "asymmetric", "fcn": "asymmetric", "fl": "load"}[t]
                                       for t in terms)) \
            == choice["chosen"][joint]


@pytest.mark.slow
def test_new_terms_fit_and_export(recordings, tmp_path):
    out = tmp_path / "params.json"
    result = run_cli("fit", "ever6", str(recordings / "train.mcap"), "-o", str(out), "--cutoff", "rate",
                     "--prior", "0", "--friction", "viscous,asymmetric,stribeck", "--stribeck-velocity", "0.2",
                     "--json")
    assert result.returncode == 0, result.stderr
    params = json.loads(out.read_text())
    assert params["friction_model"]["stribeck_velocity"] == 0.2
    j = params["joints"][0]
    assert set(params["friction"][j]) == {"fv", "fs", "fcp", "fcn"}
    urdf = tmp_path / "robot.urdf"
    result = run_cli("export", str(out), "--format", "urdf", "-o", str(urdf), "--json")
    assert result.returncode == 0, result.stderr
    dyn = ET.parse(urdf).getroot().find(f"joint[@name='{j}']/dynamics")
    fr = params["friction"][j]
    # URDF holds one dry-friction level: the mean of the two directions (repr round trip: exact)
    assert float(dyn.get("friction")) == pytest.approx(0.5 * fr["fcp"] + 0.5 * fr["fcn"], rel=1e-15)
    assert "Stribeck breakaway fs" in urdf.read_text()
    import pinocchio as pin

    pin.buildModelFromUrdf(str(urdf))  # loads
    mjcf = tmp_path / "robot.xml"
    result = run_cli("export", str(out), "--format", "mjcf", "-o", str(mjcf), "--json")
    assert result.returncode == 0, result.stderr
    lines = json.loads(result.stdout)["not_expressible"]
    assert any(line.startswith("Stribeck breakaway fs") for line in lines)
    assert any("mean of fcp and fcn" in line for line in lines)


def test_clashing_terms_are_one_line(recordings, tmp_path, capsys):
    from sysid_cli.app import main

    code = main(["fit", "ever6", str(recordings / "train.mcap"), "-o", str(tmp_path / "p.json"),
                 "--friction", "viscous,coulomb,asymmetric"])
    err = capsys.readouterr().err
    assert code == 2 and "collinear" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "p.json").exists()
