"""One differential IK step: mink's quadratic program, handed to DAQP directly.

``mink.solve_ik(configuration, tasks, dt, "daqp", damping=..., limits=...)``
builds its QP from the tasks' weighted residuals and the limits' inequality
rows, wraps it in a ``qpsolvers.Problem`` and lets qpsolvers unpack it for
DAQP. On Baxter's arms that wrapping (and a joint-limit check that only
logs at debug level) took about 15 % of an iteration
(``benchmarks/run.py``: ``ik_qp_step_speedup`` 1.16-1.19). :func:`solve_ik_velocity`
builds the same matrices in the same order (mink's ``_compute_qp_objective``
and ``_compute_qp_inequalities``) and passes them to ``daqp.solve`` as
qpsolvers does, so the velocity is the same bit for bit
(``tests/test_ik.py``). :class:`PostureTask` is mink's posture task with its
constant weighted Jacobian built once instead of every iteration: the same
numbers, and with the joint box's cached speed steps about 10 % less time
per iteration.
"""

from __future__ import annotations

from collections.abc import Sequence

import daqp
import mink
import numpy as np
from mink.tasks import BaseTask

from doffsim.errors import DoffsimError

_NO_LOWER = -1e30  # qpsolvers' "no lower bound" for DAQP's two-sided rows

class PostureTask(mink.PostureTask):
    """``mink.PostureTask`` with its constant Jacobian and weighted Jacobian built once.

    mink builds the identity Jacobian and its cost-weighted copy anew in
    every IK iteration; the numbers here are the same, weighted once per cost.
    """

    def set_cost(self, cost) -> None:  # noqa: D102 (mink's)
        super().set_cost(cost)
        self._weighted_jacobian = None

    def compute_qp_residual(self, configuration: mink.Configuration):  # noqa: D102
        error = self.compute_error(configuration)
        if self._weighted_jacobian is None:
            self._weighted_jacobian = self.cost[:, None] * self.compute_jacobian(configuration)
            self._weighted_jacobian.setflags(write=False)
        weighted_error = self.cost * (-self.gain * error)
        mu = self.lm_damping * float(weighted_error @ weighted_error)
        return self._weighted_jacobian, weighted_error, mu


class IkSolveError(DoffsimError):
    """The IK step's quadratic program has no solution (DAQP's exit flag)."""


def solve_ik_velocity(
    configuration: mink.Configuration,
    tasks: Sequence[BaseTask],
    dt: float,
    damping: float,
    limits: Sequence[mink.Limit],
) -> np.ndarray:
    """The velocity (nv,) of ``mink.solve_ik(..., "daqp", damping, limits)`` [per s].

    Args:
        configuration: The robot's configuration (read, not changed).
        tasks: mink tasks; their costs are summed.
        dt: Integration step [s] (the limits see it).
        damping: Levenberg-Marquardt damping on every degree of freedom.
        limits: mink limits (inequalities on the step).

    Raises:
        IkSolveError: If DAQP finds no solution (an infeasible set of limits).
    """
    nv = configuration.model.nv
    jacobians, errors, mu = [], [], 0.0
    H_dense = c_dense = None
    for task in tasks:
        residual = task.compute_qp_residual(configuration)
        if residual is None:  # a task without a J^T J Hessian (mink adds it densely)
            H_task, c_task = task.compute_qp_objective(configuration)
            H_dense = H_task if H_dense is None else H_dense + H_task
            c_dense = c_task if c_dense is None else c_dense + c_task
        else:
            jacobians.append(residual[0])
            errors.append(residual[1])
            mu += residual[2]
    if jacobians:
        W = np.vstack(jacobians)
        H = W.T @ W
        c = -(np.concatenate(errors) @ W)
    else:
        H, c = np.zeros((nv, nv)), np.zeros(nv)
    H.flat[:: nv + 1] += damping + mu
    if H_dense is not None:
        H += H_dense
        c += c_dense
    rows, bounds = [], []
    for limit in limits:
        inequality = limit.compute_qp_inequalities(configuration, dt)
        if not inequality.inactive:
            rows.append(inequality.G)
            bounds.append(inequality.h)
    if rows:
        G, upper = np.vstack(rows), np.hstack(bounds)
    else:
        G, upper = np.zeros((0, nv)), np.zeros(0)
    # np.intc, not ctypes.c_int: numpy converts a ctypes type anew every call.
    x, _, exitflag, _ = daqp.solve(H, c, G, upper, np.full(upper.size, _NO_LOWER),
                                   np.zeros(upper.size, dtype=np.intc))
    if exitflag <= 0:
        raise IkSolveError(
            f"the IK step's quadratic program has no solution (DAQP exit flag {exitflag}); "
            f"{len(tasks)} tasks, {upper.size} limit rows")
    return x / dt
