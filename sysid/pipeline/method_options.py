"""``sysid fit --method``: which estimation method and its settings (:class:`MethodOptions`).

A light module: the command line validates the options before any data is read, and a
least-squares fit never imports the closed-loop machinery (:mod:`sysid.pipeline.refine`).
"""

from __future__ import annotations

from dataclasses import dataclass

from sysid.errors import InputError

__all__ = ["METHODS", "MethodOptions"]

#: ``--method`` values; ``ols`` (the least-squares fit alone) is the default.
METHODS = ("ols", "idim-iv", "didim")


@dataclass(frozen=True)
class MethodOptions:
    """The estimation method and its settings.

    Attributes:
        method: one of :data:`METHODS`.
        controller_gains: ``--controller-gains`` text (:func:`parse_controller_gains`), or None
            for the loop the logs' metadata records.
        max_iterations: iterations at most (>= 1).
        tol: convergence threshold on the relative RMS change of the predicted torque, in (0, 1).
        cost_tol: DIDIM: convergence threshold on the relative decrease of the output error, in (0, 1).
    """

    method: str = "ols"
    controller_gains: str | None = None
    max_iterations: int = 20
    tol: float = 1e-2
    cost_tol: float = 1e-3

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise InputError(f"--method {self.method!r}: expected one of {', '.join(METHODS)}")
        if isinstance(self.max_iterations, bool) or not isinstance(self.max_iterations, int) or self.max_iterations < 1:
            raise InputError(f"--method-iterations {self.max_iterations!r}: expected an integer >= 1, e.g. 20")
        if not (0.0 < self.tol < 1.0):
            raise InputError(f"--method-tolerance {self.tol!r}: expected a fraction in (0, 1), e.g. 0.01")
        if not (0.0 < self.cost_tol < 1.0):
            raise InputError(f"DIDIM cost tolerance {self.cost_tol!r}: expected a fraction in (0, 1), e.g. 0.001")
        if self.method == "ols" and self.controller_gains is not None:
            raise InputError("--controller-gains is for --method idim-iv or didim (the closed-loop methods); drop it "
                             "or choose a method")
