"""Physical consistency of link parameters, and a fit that enforces it.

A link's ten parameters are physically consistent when some mass distribution has them:
exactly when its pseudo-inertia matrix (Wensing, Kim & Slotine 2017;
:func:`sysid.model.physical.pseudo_inertia`, checked by :func:`sysid.model.physical.link_consistency`)::

    J = [[Σ, h], [hᵀ, m]],   Σ = ½ tr(I)·𝟙 − I,   h = m·c

is positive definite (this implies m > 0, I positive definite and the triangle inequalities).
The paper's box bounds (eq. 7) do not guarantee it. ``--consistency lmi`` fits in the
log-Cholesky parameterisation of Rucker & Wensing (2022): ``J = U Uᵀ`` with U upper
triangular, ``U = e^α [[e^d₁, s₁₂, s₁₃, t₁], [0, e^d₂, s₂₃, t₂], [0, 0, e^d₃, t₃], [0, 0, 0, 1]]``,
so every value of the ten unconstrained numbers θ is a consistent link; CasADi's ipopt
minimises the same objective as the QP over (θ, φ) tied by φ = φ(θ), with the box bounds on φ.
The problem is convex in φ (one LMI per link), so a log-barrier interior-point method in numpy
(:mod:`sysid.estimation.lmi_barrier`) solves it first, in a tenth of ipopt's time; ipopt is the
fallback when that one cannot start or does not reach its certified gap.
"""

from __future__ import annotations

import numpy as np

from sysid.errors import SolverError
from sysid.estimation.lmi_barrier import solve_lmi_barrier
from sysid.model.physical import pseudo_inertia
from sysid.quiet import captured_fds

__all__ = ["nearest_consistent", "solve_lmi", "LMI_MARGIN"]

#: ``--consistency lmi`` keeps every link strictly inside the cone: ``J ⪰ J_min`` with
#: ``J_min = LMI_MARGIN · diag(tr(Σ₀)/3 · 𝟙₃, m₀)`` from the starting (nominal) link. Without it
#: the solution sits exactly on the boundary (a flat body, A + B − C ≈ 1e-18) and engines that
#: test the triangle inequality on their own eigen-decomposition (MuJoCo) refuse the link.
#: 1e-7 of the nominal scale is 1e5 times MuJoCo's measured round-off (1e-12 of the trace) and
#: changed the training RMSE of the README by-hand fit by 1.6e-12 N·m.
LMI_MARGIN: float = 1e-7


def _margin_phi(phi10: np.ndarray) -> np.ndarray:
    """(10,) parameters of ``J_min`` (see LMI_MARGIN) for a link whose start is ``phi10``."""
    m = abs(float(phi10[0]))
    inertia_trace = abs(float(phi10[4] + phi10[6] + phi10[9]))  # tr(I) = 2 tr(Σ)
    s = LMI_MARGIN * inertia_trace / 6.0  # each eigenvalue of Σ_min: margin · tr(Σ₀)/3
    return np.array([LMI_MARGIN * m, 0.0, 0.0, 0.0, 2 * s, 0.0, 2 * s, 0.0, 0.0, 2 * s])


def _phi_of_pseudo(j: np.ndarray) -> np.ndarray:
    """Ten link parameters of a pseudo-inertia (inverse of :func:`pseudo_inertia`)."""
    sigma = j[:3, :3]
    inertia = np.trace(sigma) * np.eye(3) - sigma
    return np.array([j[3, 3], j[0, 3], j[1, 3], j[2, 3], inertia[0, 0], inertia[0, 1], inertia[1, 1],
                     inertia[0, 2], inertia[1, 2], inertia[2, 2]])


def nearest_consistent(phi10: np.ndarray, rel_floor: float = 1e-6) -> np.ndarray:
    """The nearest strictly consistent link: the pseudo-inertia's eigenvalues raised to at least
    ``rel_floor`` × the largest (Frobenius-nearest on the cone, then pushed inside).

    Used as the LMI fit's start point when the nominal model (a CAD URDF) is not physically
    consistent: the fit must start inside the cone, whatever the prior says.
    """
    j = pseudo_inertia(phi10)
    w, v = np.linalg.eigh(j)
    top = max(float(w[-1]), 1e-12)
    w = np.maximum(w, rel_floor * top)
    return _phi_of_pseudo((v * w) @ v.T)


def _theta_of_phi(phi10: np.ndarray) -> np.ndarray:
    """Log-Cholesky coordinates of a consistent link (inverse of the parameterisation)."""
    j = pseudo_inertia(phi10)
    flip = np.eye(4)[::-1]
    lower = np.linalg.cholesky(flip @ j @ flip)
    u = flip @ lower @ flip  # upper triangular, U Uᵀ = J
    alpha = np.log(u[3, 3])
    u = u / u[3, 3]
    return np.array([alpha, np.log(u[0, 0]), np.log(u[1, 1]), np.log(u[2, 2]),
                     u[0, 1], u[1, 2], u[0, 2], u[0, 3], u[1, 3], u[2, 3]])


def _inside(phi10: np.ndarray, margin: np.ndarray) -> np.ndarray:
    """``phi10 − margin`` when that is still a consistent link (the start of θ), else ``phi10``."""
    shifted = phi10 - margin
    return shifted if np.linalg.eigvalsh(pseudo_inertia(shifted))[0] > 0 else phi10


def _phi_of_theta(ca, th):
    """CasADi expression of the ten link parameters from log-Cholesky coordinates θ (10,)."""
    alpha, d1, d2, d3, s12, s23, s13, t1, t2, t3 = (th[i] for i in range(10))
    u = ca.vertcat(
        ca.horzcat(ca.exp(d1), s12, s13, t1),
        ca.horzcat(0, ca.exp(d2), s23, t2),
        ca.horzcat(0, 0, ca.exp(d3), t3),
        ca.horzcat(0, 0, 0, 1),
    ) * ca.exp(alpha)
    j = u @ u.T
    sigma = j[:3, :3]
    inertia = ca.trace(sigma) * ca.DM.eye(3) - sigma
    return ca.vertcat(j[3, 3], j[0, 3], j[1, 3], j[2, 3], inertia[0, 0], inertia[0, 1], inertia[1, 1],
                      inertia[0, 2], inertia[1, 2], inertia[2, 2])


def solve_lmi(H: np.ndarray, g: np.ndarray, lower: np.ndarray, upper: np.ndarray, n_links: int,
              start: np.ndarray, max_iter: int = 500, scale: np.ndarray | None = None) -> np.ndarray:
    """Minimise ``½ φᵀHφ + gᵀφ`` over consistent links, with the box bounds on φ.

    Each link is ``φ(θ) + φ_min``: its pseudo-inertia is at least ``J_min`` (LMI_MARGIN), so
    the result is strictly positive definite.

    Args:
        H: (p, p) Hessian; g: (p,) linear term; lower, upper: (p,) box bounds.
        n_links: the first 10·n_links parameters are links; the rest (friction) stay linear.
        start: (p,) a starting point; links that are not strictly consistent are replaced by
            :func:`nearest_consistent` (a CAD prior often is not).
        scale: (p,) positive parameter scales for the solver (default: the bounds' widths, or
            max(|start|, 1) where a bound is infinite).

    Returns:
        (p,) the minimiser.

    The barrier method of :mod:`sysid.estimation.lmi_barrier` solves it first (strictly
    feasible, its gap certified); CasADi's ipopt on the log-Cholesky form is the fallback when
    that one cannot start or stalls.

    Raises:
        SolverError: neither converged.
    """
    if scale is None:
        scale = np.where(np.isfinite(upper - lower) & (upper > lower), upper - lower, np.maximum(np.abs(start), 1.0))
    links, margins, inside = [], [], []
    for k in range(n_links):
        link = np.asarray(start[10 * k: 10 * k + 10], dtype=float)
        eig = np.linalg.eigvalsh(pseudo_inertia(link))
        if not eig[0] > 1e-9 * abs(eig[-1]):
            link = nearest_consistent(link)
        margins.append(_margin_phi(link))
        inside.append(_inside(link, margins[-1]))
        links.append(_theta_of_phi(inside[-1]))
    theta0 = np.concatenate(links)
    begin = np.concatenate([x + m for x, m in zip(inside, margins)]
                           + [np.clip(start[10 * n_links:], lower[10 * n_links:], upper[10 * n_links:])])
    found = solve_lmi_barrier(H, g, lower, upper, n_links, begin, margins, scale)
    if found is not None:
        return found
    # the barrier method could not start (a link's start outside its box) or stalled: ipopt
    import casadi as ca

    lifted = _solve_lifted(ca, H, g, lower, upper, n_links, start, max_iter, scale, theta0, margins)
    if lifted is not None:
        return lifted
    # Rarely (the Kinova torque-sensor fit at 12 Hz without a prior) the lifted problem runs out
    # of iterations where the substituted one converges: that one is the reference.
    return _solve_substituted(ca, H, g, lower, upper, n_links, start, max_iter, scale, theta0, margins)


_IPOPT = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.tol": 1e-12,
          "ipopt.acceptable_tol": 1e-9}


def _converged(solver) -> bool:
    stats = solver.stats()
    return bool(stats.get("success", False)) or stats.get("return_status") == "Solved_To_Acceptable_Level"


def _solve_lifted(ca, H, g, lower, upper, n_links, start, max_iter, scale, theta0, margins) -> np.ndarray | None:
    """The minimiser over (θ, y = φ / scale) tied per link, or None when ipopt did not converge.

    The objective is then a constant quadratic in y and each constraint involves one link's 20
    numbers, so CasADi's MX graph and the Lagrangian's Hessian stay small: building the solver
    takes 0.17 s for 7 links where the substituted SX form (φ(θ) inside the quadratic) takes
    1.5–1.9 s.
    """
    p, n_in = len(g), 10 * n_links
    ts = ca.SX.sym("theta", 10)
    link_map = ca.Function("phi_of_theta", [ts], [_phi_of_theta(ca, ts)])

    def link_y(theta, k):  # a link's scaled parameters from its θ (MX, or numbers for the start)
        return (link_map(theta) + ca.DM(margins[k])) / ca.DM(scale[10 * k: 10 * k + 10])

    x = ca.MX.sym("x", n_in + p)
    th, ys = x[:n_in], x[n_in:]
    ties = [ys[10 * k: 10 * k + 10] - link_y(th[10 * k: 10 * k + 10], k) for k in range(n_links)]
    hs = H * np.outer(scale, scale)
    objective = 0.5 * ca.dot(ys, ca.mtimes(ca.DM(hs), ys)) + ca.dot(ca.DM(g * scale), ys)
    lb = np.where(np.isfinite(lower), lower / scale, -np.inf)
    ub = np.where(np.isfinite(upper), upper / scale, np.inf)
    y_links = (np.concatenate([np.asarray(link_y(theta0[10 * k: 10 * k + 10], k)).ravel() for k in range(n_links)])
               if n_links else np.zeros(0))
    y_rest = np.clip(start[n_in:], lower[n_in:], upper[n_in:]) / scale[n_in:]
    with captured_fds(1, 2):
        solver = ca.nlpsol("sysid_lmi", "ipopt", {"x": x, "f": objective, "g": ca.vertcat(*ties)},
                           dict(_IPOPT, **{"ipopt.max_iter": max_iter}))
        x0 = np.concatenate([theta0, np.clip(y_links, lb[:n_in], ub[:n_in]), y_rest])
        result = solver(x0=x0, lbg=0.0, ubg=0.0, lbx=np.concatenate([np.full(n_in, -np.inf), lb]),
                        ubx=np.concatenate([np.full(n_in, np.inf), ub]))
    if not _converged(solver):
        return None
    out = np.asarray(result["x"]).ravel()
    links_out = [np.asarray(link_map(out[10 * k: 10 * k + 10])).ravel() + margins[k] for k in range(n_links)]
    return np.concatenate(links_out + [out[2 * n_in:] * scale[n_in:]])


def _solve_substituted(ca, H, g, lower, upper, n_links, start, max_iter, scale, theta0, margins) -> np.ndarray:
    """The minimiser over θ with φ(θ) substituted into the objective, the box on φ(θ) as constraints.

    Raises:
        SolverError: ipopt did not converge.
    """
    p, n_in = len(g), 10 * n_links
    th = ca.SX.sym("theta", n_in)
    rest = ca.SX.sym("rest", p - n_in)
    phi = ca.vertcat(*[_phi_of_theta(ca, th[10 * k: 10 * k + 10]) + ca.DM(margins[k]) for k in range(n_links)], rest)
    hs = H * np.outer(scale, scale)
    ys = phi / scale
    objective = 0.5 * ca.dot(ys, ca.mtimes(ca.DM(hs), ys)) + ca.dot(ca.DM(g * scale), ys)
    lb = np.where(np.isfinite(lower), lower / scale, -np.inf)
    ub = np.where(np.isfinite(upper), upper / scale, np.inf)
    with captured_fds(1, 2):
        solver = ca.nlpsol("sysid_lmi_substituted", "ipopt", {"x": ca.vertcat(th, rest), "f": objective, "g": ys[:n_in]},
                           dict(_IPOPT, **{"ipopt.max_iter": max_iter}))
        x0 = np.concatenate([theta0, np.clip(start[n_in:], lower[n_in:], upper[n_in:])])
        result = solver(x0=x0, lbg=lb[:n_in], ubg=ub[:n_in], lbx=np.concatenate([np.full(n_in, -np.inf), lower[n_in:]]),
                        ubx=np.concatenate([np.full(n_in, np.inf), upper[n_in:]]))
    if not _converged(solver):
        raise SolverError(f"consistent (LMI) fit did not converge: ipopt says {solver.stats().get('return_status')}; "
                          "widen the bounds or drop --consistency lmi")
    x = np.asarray(result["x"]).ravel()
    return np.asarray(ca.Function("phi", [th, rest], [phi])(x[:n_in], x[n_in:])).ravel()
