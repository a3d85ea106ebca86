"""YAML 1.2 floats in the YAML sysid reads (sysid/yaml12.py)."""

from __future__ import annotations

import math

import yaml

from sysid.yaml12 import safe_load


def test_numbers_people_write_are_numbers() -> None:
    text = "a: 2e-5\nb: 1E3\nc: .5\nd: 5.\ne: -1.5e+3\nf: .inf\ng: 12\nh: '2e-5'\ni: e5\nj: .\nk: 1.2.3\n"
    assert yaml.safe_load(text)["a"] == "2e-5"  # what PyYAML (YAML 1.1) makes of it
    got = safe_load(text)
    assert got["a"] == 2e-5 and got["b"] == 1000.0 and got["c"] == 0.5 and got["d"] == 5.0 and got["e"] == -1500.0
    assert math.isinf(got["f"]) and got["g"] == 12 and isinstance(got["g"], int)
    assert got["h"] == "2e-5" and got["i"] == "e5" and got["j"] == "." and got["k"] == "1.2.3"  # strings stay strings


def test_a_motors_file_with_2e_minus_5_loads(tmp_path) -> None:
    """The issue's probe: ``rotor_inertia: 2e-5`` was refused as a string."""
    import re

    from sysid.model import load_robot
    from sysid.model.bundled import robot_dir

    path = tmp_path / "m.yaml"
    path.write_text(re.sub(r"rotor_inertia: *[0-9.e-]+", "rotor_inertia: 2e-5",
                           (robot_dir("ever6") / "motors.yaml").read_text()))
    robot = load_robot("ever6", motors=path)
    assert all(m.rotor_inertia == 2e-5 for m in robot.motors)
