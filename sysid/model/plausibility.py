"""Is an identified link plausible against its nominal? One rule for ``fit`` and ``check``.

A fit can be physically consistent and still wrong by orders of magnitude: a current column in
milliamperes read as amperes makes a UR5 upper arm of 3929 kg (nominal 8.4 kg). A link whose
mass, or whose rotational inertia about its centre of mass (its trace, which does not depend
on the frame it is written in), is more than :data:`FACTOR` times its nominal value or less
than a :data:`FACTOR`-th of it is implausible: ``sysid fit`` says so in a warning
(``implausible:``, in ``fit.warnings`` and on stderr) and ``sysid check`` of the export
fails unless ``--allow-implausible``. Differences below :data:`MASS_FLOOR_KG` and
:data:`INERTIA_FLOOR_KGM2` are never flagged (a light link's nominal is often a guess).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["FACTOR", "INERTIA_FLOOR_KGM2", "MASS_FLOOR_KG", "NOMINAL_MARKER", "implausible_in_export",
           "implausible_links", "implausible_model", "link_masses", "mass_and_trace", "nominal_line"]

#: The start of the line of an exported model's comment block that holds each identified link's
#: nominal (mass, inertia trace about the COM), as JSON: what ``sysid check`` compares against.
NOMINAL_MARKER = "sysid nominal inertials (kg, kg.m2 about the COM):"
_SUFFIXES = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")

#: An identified mass or inertia more than this many times its nominal value (or less than its
#: inverse) is implausible. A unit mistake is a factor of 1000; the real Kinova Gen3 logs (an
#: unknown payload on the wrist) fit its bracelet link at 3.3x the URDF's 0.5 kg, a right answer
#: this factor leaves alone; a link made 5x heavier is flagged.
FACTOR = 4.0
#: Mass differences below this [kg] are never flagged.
MASS_FLOOR_KG = 0.1
#: Differences of the inertia's trace about the centre of mass below this [kg·m²] are never flagged.
INERTIA_FLOOR_KGM2 = 1e-3


def mass_and_trace(block: Sequence[float]) -> tuple[float, float]:
    """Mass [kg] and trace of the rotational inertia about the centre of mass [kg·m²] of one link.

    Args:
        block: (10,) standard parameters ``[m, m·cx, m·cy, m·cz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz]``
            (inertia about the link frame's origin, pinocchio's order).
    """
    v = np.asarray(block, dtype=float)
    m, h = float(v[0]), v[1:4]
    trace_origin = float(v[4] + v[6] + v[9])
    return m, trace_origin - (2.0 * float(h @ h) / m if m > 0 else 0.0)  # parallel-axis theorem on the trace


def _off(value: float, nominal: float, floor: float) -> float | None:
    """The ratio value/nominal when it is outside [1/FACTOR, FACTOR] by more than ``floor``, else None."""
    if not (np.isfinite(value) and np.isfinite(nominal)) or nominal <= 0:
        return None
    if value > FACTOR * nominal + floor or value < nominal / FACTOR - floor:
        return value / nominal
    return None


def implausible_links(links: Sequence[str], identified: Sequence[tuple[float, float]],
                      nominal: Sequence[tuple[float, float]]) -> list[str]:
    """One line per link whose identified mass or inertia is implausible against its nominal.

    Args:
        links: n link names.
        identified: n (mass [kg], inertia trace about the COM [kg·m²]) as identified.
        nominal: n the same, nominal.

    Returns:
        Lines such as ``"link upper_arm_link: mass 42 kg, 5x its nominal 8.39 kg"``.
    """
    out = []
    for link, (m, tr), (m0, tr0) in zip(links, identified, nominal):
        parts = []
        ratio = _off(m, m0, MASS_FLOOR_KG)
        if ratio is not None:
            parts.append(f"mass {m:.4g} kg, {ratio:.3g}x its nominal {m0:.4g} kg")
        ratio = _off(tr, tr0, INERTIA_FLOOR_KGM2)
        if ratio is not None:
            parts.append(f"inertia (trace about the COM) {tr:.4g} kg·m², {ratio:.3g}x its nominal {tr0:.4g} kg·m²")
        if parts:
            out.append(f"link {link}: " + "; ".join(parts))
    return out


def link_masses(links: Sequence[str], names: Sequence[str], values: Sequence[float]) -> list[tuple[float, float]]:
    """(mass, inertia trace about the COM) of each link from named standard parameters (``link.m``, ...)."""
    index = {n: k for k, n in enumerate(names)}
    values = np.asarray(values, dtype=float)
    return [mass_and_trace([values[index[f"{link}.{p}"]] for p in _SUFFIXES]) for link in links]


def nominal_line(links: Sequence[str], nominal: Sequence[tuple[float, float]]) -> str:
    """The comment line an export carries for :func:`implausible_in_export` (``NOMINAL_MARKER`` + JSON)."""
    import json

    table = {link: [float(f"{m:.6g}"), float(f"{tr:.6g}")] for link, (m, tr) in zip(links, nominal)}
    return f"{NOMINAL_MARKER} {json.dumps(table, separators=(',', ':'))}"


def implausible_in_export(text: str, links: dict[str, tuple[float, float]]) -> list[str]:
    """:func:`implausible_links` of a model file written by ``sysid export`` (empty for any other file).

    Args:
        text: the URDF or MJCF text (its comment block holds the :data:`NOMINAL_MARKER` line).
        links: link (or body) name -> (mass [kg], inertia trace about the COM [kg·m²]) as written.
    """
    import json

    start = text.find(NOMINAL_MARKER)
    if start < 0:
        return []
    line = text[start + len(NOMINAL_MARKER):].split("\n", 1)[0]
    try:
        nominal = json.loads(line)
    except ValueError:
        return []
    if not isinstance(nominal, dict):
        return []
    names = [n for n in nominal if n in links and isinstance(nominal[n], list) and len(nominal[n]) == 2]
    return implausible_links(names, [links[n] for n in names], [tuple(nominal[n]) for n in names])


def implausible_model(model, check) -> list[str]:
    """:func:`implausible_in_export` of the file ``sysid check`` read.

    Args:
        model: the URDF or MJCF path (a bundled robot name: nothing to compare, empty).
        check: its :class:`sysid.model.physical.ModelCheck` (each link's mass and principal
            moments about its COM, as written).
    """
    from pathlib import Path

    path = Path(model)
    if not path.is_file():
        return []
    try:
        with open(path, encoding="utf-8", errors="replace") as handle:
            text = handle.read(4 << 20)  # the comment block is at the top of the file
    except OSError:
        return []
    links = {c.link: (float(c.mass), float(sum(c.principal_moments))) for c in check.links}
    return implausible_in_export(text, links)
