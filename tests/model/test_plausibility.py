"""The plausibility rule of fit and check (sysid/model/plausibility.py)."""

from __future__ import annotations

import numpy as np

from sysid.model.plausibility import (FACTOR, implausible_in_export, implausible_links, mass_and_trace, nominal_line)


def test_trace_about_the_com_follows_the_parallel_axis_theorem() -> None:
    # a point mass of 2 kg at (0.3, 0, 0): about the origin Iyy = Izz = 2·0.09, about its COM zero
    m, c = 2.0, np.array([0.3, 0.0, 0.0])
    block = [m, *(m * c), 0.0, 0.0, m * 0.09, 0.0, 0.0, m * 0.09]
    mass, trace = mass_and_trace(block)
    assert mass == 2.0 and abs(trace) < 1e-15  # exact up to round-off of 0.3² (1e-17)


def test_five_times_heavier_is_flagged_and_noise_is_not() -> None:
    nominal = [(8.4, 0.5), (0.05, 1e-4)]
    lines = implausible_links(["upper", "tiny"], [(5 * 8.4, 0.5), (0.2, 1e-4)], nominal)
    assert len(lines) == 1 and lines[0].startswith("link upper: mass 42 kg, 5x its nominal 8.4 kg")
    # within the factor, or off by less than the floors (a 50 g link weighing 200 g: 4x, but 150 g), nothing
    assert implausible_links(["upper"], [(FACTOR * 8.4, 0.5 / FACTOR)], nominal[:1]) == []
    assert "inertia" in implausible_links(["upper"], [(8.4, 0.001)], nominal[:1])[0]


def test_an_export_carries_its_nominals_and_is_judged_by_them() -> None:
    line = nominal_line(["upper"], [(8.4, 0.5)])
    text = f"<robot><!--\n  {line}\n  other provenance\n--><link name='upper'/></robot>"
    assert implausible_in_export(text, {"upper": (8.4, 0.5)}) == []
    assert "link upper: mass 42 kg" in implausible_in_export(text, {"upper": (42.0, 0.5)})[0]
    assert implausible_in_export("<robot/>", {"upper": (42.0, 0.5)}) == []  # not an export of sysid: no nominal
