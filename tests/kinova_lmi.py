"""Kinova Gen3: the barrier LMI fit against CasADi's ipopt on every consistent fit of the
cross-validation table (``python -m tests.kinova_lmi current|sensor``; README "Consistency").

Every call of :func:`sysid.estimation.consistency.solve_lmi` that :func:`tests.kinova_cv.table`
makes (each cut-off and prior, for ``--consistency lmi`` and for the cost report) is solved
twice: as ``sysid fit`` does (the barrier method first) and with ipopt alone (the barrier
disabled). Printed: how often each converged, the objective difference relative to |f|
(negative: the barrier's minimum is lower), and both solvers' times. A script, not a test: it
measures, it asserts nothing.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

__all__ = ["compare"]


def compare(kind: str) -> list[dict]:
    """One row per LMI problem: {barrier_s, ipopt_s, ipopt_ok, df_rel, fell_back}."""
    import sysid.estimation.consistency as cons
    import sysid.estimation.fit as fit
    from sysid.errors import SolverError

    from tests.kinova_cv import table

    rows: list[dict] = []
    solve = cons.solve_lmi
    barrier = cons.solve_lmi_barrier

    def both(H, g, lower, upper, n_links, start, max_iter=500, scale=None):
        used = []
        cons.solve_lmi_barrier = lambda *a: used.append(barrier(*a)) or used[-1]
        start_s = time.perf_counter()
        x = solve(H, g, lower, upper, n_links, start, max_iter, scale)
        barrier_s = time.perf_counter() - start_s
        cons.solve_lmi_barrier = lambda *a: None
        start_s = time.perf_counter()
        try:
            ref = solve(H, g, lower, upper, n_links, start, max_iter, scale)
        except SolverError:
            ref = None
        ipopt_s = time.perf_counter() - start_s
        cons.solve_lmi_barrier = barrier

        def f(v):
            return 0.5 * v @ H @ v + g @ v

        rows.append({"barrier_s": barrier_s, "ipopt_s": ipopt_s, "ipopt_ok": ref is not None,
                     "fell_back": used[-1] is None,
                     "df_rel": None if ref is None else (f(x) - f(np.clip(ref, lower, upper))) / abs(f(ref))})
        return x

    fit.solve_lmi = both
    try:
        with tempfile.TemporaryDirectory() as tmp:
            table(kind, Path(tmp))
    finally:
        fit.solve_lmi = solve
    return rows


def main(kind: str) -> None:
    rows = compare(kind)
    df = np.array([r["df_rel"] for r in rows if r["df_rel"] is not None])
    tb, ti = np.array([r["barrier_s"] for r in rows]), np.array([r["ipopt_s"] for r in rows])
    print(f"{kind}: {len(rows)} LMI problems; barrier fell back to ipopt {sum(r['fell_back'] for r in rows)}, "
          f"ipopt alone failed {sum(not r['ipopt_ok'] for r in rows)}")
    print(f"  f(barrier) - f(ipopt) relative to |f|: max {df.max():.2e}, min {df.min():.2e}; "
          f"barrier lower by > 1e-9 |f| in {int((df < -1e-9).sum())}")
    print(f"  seconds: barrier median {np.median(tb):.3f} max {tb.max():.3f}; "
          f"ipopt median {np.median(ti):.3f} max {ti.max():.3f}")


if __name__ == "__main__":  # pragma: no cover
    main(sys.argv[1] if len(sys.argv) > 1 else "current")
