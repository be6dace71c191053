"""Many small box-constrained quadratic programs at once, solved exactly.

``minimize ½ xᵀ H x + cᵀ x  subject to  lb <= x <= ub`` for a batch of
strictly convex problems (H symmetric positive definite), by block principal
pivoting (Júdice & Pires 1994, "A block principal pivoting algorithm for
large-scale strictly monotone linear complementarity problems"; the box
version as in Kim & Park 2008 for NNLS). Each variable is free, at its lower
or at its upper bound; the free ones solve the reduced linear system with
the others held at their bounds. A partition is optimal when every free
variable lies within its bounds and every bound variable's gradient pushes
it outward (KKT). Infeasible variables are exchanged all at once; a problem
whose count of infeasible variables has not fallen for
:data:`EXCHANGE_PATIENCE` rounds exchanges only its highest-index infeasible
variable (Murty's rule), which cannot cycle. The solution is the unique
optimum. An active-set solver such as DAQP (as mink calls it) stops once
every constraint holds to its primal tolerance, so where the optimum of
fewer constraints oversteps a bound by less than that it returns that
point instead; ``primal_tolerance`` does the same, started from all
variables free as DAQP starts from no active constraint.

The IK step of :mod:`doffsim.ik.batch` is such a problem per chain (seven
joints, the joint box of :class:`doffsim.ik.limits.JointBoxLimit`).
"""

from __future__ import annotations

import numpy as np

from doffsim.errors import DoffsimError

#: Full exchanges allowed without progress before the single-exchange rule.
EXCHANGE_PATIENCE = 3
#: Rounds after which a problem that is still not optimal is an error.
MAX_ROUNDS = 200
#: KKT tolerance, relative to the problem's scale.
KKT_TOLERANCE = 1e-12

_FREE, _LOWER, _UPPER = 0, -1, 1


class BoxQpError(DoffsimError):
    """A box QP did not reach its optimum (not strictly convex, or bounds crossed)."""


def solve_box_qp(
    H: np.ndarray,
    c: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    state: np.ndarray | None = None,
    primal_tolerance: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """The minimisers of m box QPs.

    Args:
        H: (m, k, k) symmetric positive definite.
        c: (m, k).
        lower: (m, k) lower bounds.
        upper: (m, k) upper bounds, at least ``lower``.
        state: (m, k) int8 start partition (−1 lower, 0 free, +1 upper), e.g.
            the previous solve's; default all free.
        primal_tolerance: A free variable this far [x's unit] beyond its bound
            is accepted where it is, as DAQP accepts a constraint violated
            by less than its ``primal_tol`` (1e-6 by default, as mink calls
            it); 0: exact (the solution is clipped to the box).

    Returns:
        ``(x (m, k), state (m, k))``: the optimum and its partition.

    Raises:
        BoxQpError: If crossed bounds are given, or a problem is not solved
            within :data:`MAX_ROUNDS` rounds.
    """
    m, k = c.shape
    if np.any(lower > upper):
        bad = tuple(int(i) for i in np.argwhere(lower > upper)[0])
        raise BoxQpError(f"box QP bounds cross at {bad}: {lower[bad]} > {upper[bad]}")
    state = np.zeros((m, k), dtype=np.int8) if state is None else state.astype(np.int8)
    x = np.empty((m, k))
    best = np.full(m, k + 1)
    stuck = np.zeros(m, dtype=np.int64)
    todo = np.arange(m)
    eye = np.eye(k, dtype=bool)
    scale = 1.0 + np.abs(c).max(axis=1) + np.abs(H).max(axis=(1, 2))
    for _ in range(MAX_ROUNDS):
        Ht, ct, lo, up, st = H[todo], c[todo], lower[todo], upper[todo], state[todo]
        free = st == _FREE
        held = np.where(st == _LOWER, lo, np.where(st == _UPPER, up, 0.0))
        both = free[:, :, None] & free[:, None, :]
        A = np.where(both, Ht, np.where(eye & ~free[:, :, None], 1.0, 0.0))
        rhs = np.where(free, -ct - np.einsum("mij,mj->mi", Ht, held), held)
        xt = np.linalg.solve(A, rhs[:, :, None])[:, :, 0]
        g = np.einsum("mij,mj->mi", Ht, xt) + ct
        tol = KKT_TOLERANCE * scale[todo, None]
        below = free & (xt < lo - np.maximum(tol, primal_tolerance))
        above = free & (xt > up + np.maximum(tol, primal_tolerance))
        release = ((st == _LOWER) & (g < -tol)) | ((st == _UPPER) & (g > tol))
        bad = below | above | release
        count = bad.sum(axis=1)
        done = count == 0
        x[todo[done]] = xt[done] if primal_tolerance else np.clip(xt[done], lo[done], up[done])
        improved = count < best[todo]
        best[todo] = np.minimum(best[todo], count)
        stuck[todo] = np.where(improved, 0, stuck[todo] + 1)
        single = stuck[todo] >= EXCHANGE_PATIENCE
        if single.any():  # Murty: only the highest-index infeasible variable
            last = k - 1 - np.argmax(bad[:, ::-1], axis=1)
            only = np.zeros_like(bad)
            only[np.arange(len(todo)), last] = True
            bad = np.where(single[:, None], bad & only, bad)
        new = np.where(bad & below, _LOWER, np.where(bad & above, _UPPER,
                                                     np.where(bad & release, _FREE, st)))
        state[todo] = new.astype(np.int8)
        todo = todo[~done]
        if not todo.size:
            return x, state
    raise BoxQpError(f"{todo.size} of {m} box QPs not solved in {MAX_ROUNDS} rounds")
