"""The hug scenario through the same clearance machinery: its body is an environment shape."""

from __future__ import annotations

import numpy as np

from sysid.collision.scenario import scenario_clearance
from sysid.scenarios import ScenarioSpec, run_scenario
from sysid.scenarios.hug import environment


def test_hug_arms_touch_the_body_and_nothing_else():
    spec = ScenarioSpec(name="hug", robot="ever6", model="nominal", target_width=0.5, duration=5.0)
    result = run_scenario(spec)
    report = scenario_clearance(result, *environment(spec))
    assert report.ok, report.lines()[:1]  # arms against each other, chest and head: clear
    assert report.min_clearance > 0.03  # the closest, upper arm to chest at rest, keeps 45 mm
    assert report.contacts and all(c.pair.endswith("| body") for c in report.contacts)
    # whenever the simulated body pushes the right arm (BodyContact's own point test), coal sees
    # one of the right forearm/hand capsules inside the body ellipsoid
    pushed = np.abs(result.log.tau_ext_true[:, list(result.joints).index("r_joint2")]) > 1e-9
    cols = [report.pairs.index(p) for p in ("r_link5/link5 | body", "r_link6/link6 | body")]
    inside = report.distances[:, cols].min(axis=1) < 0.0
    assert pushed.any() and np.all(inside[pushed])
