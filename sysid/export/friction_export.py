"""A fit's friction terms in engine formats: URDF ``<dynamics>`` and MJCF joint attributes.

The mapping of each term is declared in its entry of the friction table
(:data:`sysid.regressor.friction.FRICTION_TERMS`: ``urdf``, ``mjcf``, ``not_exported``); these
functions only read it.
"""

from __future__ import annotations

from collections.abc import Mapping

from sysid.regressor.friction import FRICTION_TERMS

__all__ = ["export_values", "not_exported"]


def export_values(target: str, values: Mapping[str, float]) -> dict[str, float]:
    """One joint's friction terms as the attributes of an engine format.

    Args:
        target: ``"urdf"`` (``<dynamics damping friction>``) or ``"mjcf"`` (joint ``damping``,
            ``frictionloss``, ``armature``).
        values: term -> value of the joint (SI).

    Returns:
        attribute -> value, every attribute the format takes (0 where no term maps to it).
    """
    out: dict[str, float] = {}
    for term in FRICTION_TERMS:
        mapping = getattr(term, target)
        if mapping is not None:
            out[mapping[0]] = out.get(mapping[0], 0.0) + mapping[1] * float(values.get(term.name, 0.0))
    return out


def not_exported(target: str, friction: Mapping[str, Mapping[str, float]], unit_dot: bool = True) -> list[str]:
    """What an engine format loses of the identified friction, one line per term (for the provenance).

    Args:
        target: ``"urdf"`` or ``"mjcf"``.
        friction: joint -> {term: value}.
        unit_dot: write units with a dot (N.m) rather than a middle dot.

    Returns:
        Lines ``"<label> <name>: <why>: <joint value unit>, ..."`` for the terms that are non-zero
        somewhere and that the format holds partly (weight != 1) or not at all; mass-matrix terms
        in URDF are left to the caller (it reports the whole armature).
    """
    lines = []
    for term in FRICTION_TERMS:
        mapping = getattr(term, target)
        if (mapping is not None and mapping[1] == 1.0) or (term.in_mass_matrix and target == "urdf"):
            continue
        held = {j: v[term.name] for j, v in friction.items() if v.get(term.name)}
        if held:
            unit = term.unit.replace("·", ".") if unit_dot else term.unit
            lines.append(f"{term.label} {term.name}: {target.upper()} has {term.not_exported}: "
                         + ", ".join(f"{j} {v:.6g} {unit}" for j, v in held.items()))
    return lines
