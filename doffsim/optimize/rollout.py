"""Batched, threaded evaluation of candidate control sequences with ``mujoco.rollout``.

The shooting optimiser scores every candidate trajectory by simulating it.
:class:`RolloutEvaluator` does this for a whole batch at once with MuJoCo's
native rollout (``mujoco.rollout.Rollout``, C++ thread pool, GIL released):

* one persistent ``Rollout(nthread=...)`` object (its thread pool is started
  once, not per call) and one ``mujoco.MjData`` per thread;
* preallocated output arrays ``state (batch, nstep, nstate)`` and
  ``sensordata (batch, nstep, nsensordata)`` and the per-batch model list,
  cached per ``(batch, nstep)`` and reused (a handful of shapes is kept);
* the checks are done here, once, cheaply (shapes, finiteness), and the call
  goes through ``skip_checks=True`` so MuJoCo's Python wrapper neither
  re-validates, tiles nor allocates.

State specification
    States are ``mjSTATE_FULLPHYSICS`` vectors: time, qpos, qvel, act,
    actuator history, plugin state and plastic state, concatenated in that
    order (:attr:`RolloutEvaluator.state_slices` gives each part's columns);
    ``nstate = mj_stateSize(model, mjSTATE_FULLPHYSICS)``. An initial state
    can be read from an ``MjData`` with :func:`full_physics_state`. Controls
    follow ``control_spec`` (default ``mjSTATE_CTRL``: ``ncontrol = nu``,
    actuator controls, e.g. position-actuator targets [rad]).

Semantics (those of ``mujoco.rollout``)
    Each rollout starts from freshly reset data (``mj_resetData``, so zero
    warm start unless ``initial_warmstart`` is given), sets the initial state,
    then for every step ``t`` sets ``controls[t]``, calls ``mj_step`` and
    records the state *after* the step in ``states[t]`` and the sensor
    values computed during that step (i.e. at the pre-step state, as
    ``mj_step`` computes them) in ``sensordata[t]``. Results do not depend on
    the number of threads. If a rollout diverges (MuJoCo warning), MuJoCo
    holds its last state for the remaining steps.

Returned arrays are the evaluator's buffers: they stay valid until the next
:meth:`RolloutEvaluator.run` with the same ``(batch, nstep)``; pass
``copy=True`` to keep them. An evaluator is not safe to call from several
Python threads at once.
"""

from __future__ import annotations

import os
from collections.abc import Mapping

import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from doffsim.errors import InvalidValueError, ModelError
from doffsim.validation import FrozenMap

FULLPHYSICS = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)

#: Parts of mjSTATE_FULLPHYSICS, in mj_getState's order.
_FULLPHYSICS_PARTS = (
    ("time", mujoco.mjtState.mjSTATE_TIME),
    ("qpos", mujoco.mjtState.mjSTATE_QPOS),
    ("qvel", mujoco.mjtState.mjSTATE_QVEL),
    ("act", mujoco.mjtState.mjSTATE_ACT),
    ("history", mujoco.mjtState.mjSTATE_HISTORY),
    ("plugin", mujoco.mjtState.mjSTATE_PLUGIN),
    ("plastic", mujoco.mjtState.mjSTATE_PLASTIC),
)

#: Output buffers kept per evaluator (distinct (batch, nstep) shapes).
_MAX_CACHED_SHAPES = 4


def full_physics_state(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """The mjSTATE_FULLPHYSICS state (nstate,) of ``data``, e.g. as a rollout's initial state."""
    state = np.empty(mujoco.mj_stateSize(model, FULLPHYSICS))
    mujoco.mj_getState(model, data, state, FULLPHYSICS)
    return state


def _as_float_array(name: str, value: object) -> np.ndarray:
    arr = np.asarray(value)
    if arr.dtype.kind not in "iuf":
        raise InvalidValueError(f"{name} must be an array of real numbers; got dtype {arr.dtype}")
    arr = np.ascontiguousarray(arr, dtype=np.float64)
    if not np.isfinite(arr).all():
        where = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
        raise InvalidValueError(
            f"{name} must contain only finite values; got {arr[where]} at index {where}"
        )
    return arr


class RolloutEvaluator:
    """Evaluates batches of open-loop control sequences with threaded ``mujoco.rollout``.

    Args:
        model: The MuJoCo model (not copied: do not change it while in use).
        nthread: Worker threads; ``None``: the CPUs this process may use;
            0: run on the calling thread.
        control_spec: ``mjtState`` bits of a control vector (within
            ``mjSTATE_USER``); default ``mjSTATE_CTRL``.
        chunk_size: Rollouts per thread-pool task; ``None``: MuJoCo's default
            ``max(1, batch / (10 · nthread))``.

    Attributes:
        model: The model.
        nthread: Worker threads (0: calling thread).
        nstate: Length of a mjSTATE_FULLPHYSICS state.
        ncontrol: Length of a control vector.
        nsensordata: Length of the sensor data.
        state_slices: Columns of each FULLPHYSICS part in a state vector
            (``"time"``, ``"qpos"``, ``"qvel"``, ``"act"``, ``"history"``,
            ``"plugin"``, ``"plastic"``).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        nthread: int | None = None,
        *,
        control_spec: int = int(mujoco.mjtState.mjSTATE_CTRL),
        chunk_size: int | None = None,
    ) -> None:
        if not isinstance(model, mujoco.MjModel):
            raise InvalidValueError(f"model must be a mujoco.MjModel; got {type(model).__name__}")
        if nthread is None:
            nthread = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 0
            nthread = nthread or (os.cpu_count() or 1)
        if isinstance(nthread, bool) or not isinstance(nthread, (int, np.integer)) or nthread < 0:
            raise InvalidValueError(f"nthread must be None or an integer >= 0; got {nthread!r}")
        user = int(mujoco.mjtState.mjSTATE_USER)
        if (
            isinstance(control_spec, bool)
            or not isinstance(control_spec, (int, np.integer))
            or control_spec & ~user
        ):
            raise InvalidValueError(
                f"control_spec must be mjtState bits within mjSTATE_USER ({user}); "
                f"got {control_spec!r}"
            )
        if chunk_size is not None and (
            isinstance(chunk_size, bool)
            or not isinstance(chunk_size, (int, np.integer))
            or chunk_size < 1
        ):
            raise InvalidValueError(
                f"chunk_size must be None or an integer >= 1; got {chunk_size!r}"
            )
        self.model = model
        self.nthread = int(nthread)
        self.control_spec = int(control_spec)
        self.chunk_size = None if chunk_size is None else int(chunk_size)
        self.nstate = mujoco.mj_stateSize(model, FULLPHYSICS)
        self.ncontrol = mujoco.mj_stateSize(model, self.control_spec)
        self.nsensordata = int(model.nsensordata)
        slices, start = {}, 0
        for name, bit in _FULLPHYSICS_PARTS:
            size = mujoco.mj_stateSize(model, int(bit))
            slices[name] = slice(start, start + size)
            start += size
        assert start == self.nstate
        self.state_slices: Mapping[str, slice] = FrozenMap(slices)
        self._data = [mujoco.MjData(model) for _ in range(max(1, self.nthread))]
        self._rollout: mj_rollout.Rollout | None = mj_rollout.Rollout(nthread=self.nthread)
        self._buffers: dict[tuple[int, int], tuple[list, np.ndarray, np.ndarray]] = {}

    def __enter__(self) -> RolloutEvaluator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Stops the thread pool; later :meth:`run` calls raise :class:`ModelError`."""
        if self._rollout is not None:
            self._rollout.close()
            self._rollout = None
        self._buffers.clear()

    def _outputs(self, batch: int, nstep: int) -> tuple[list, np.ndarray, np.ndarray]:
        key = (batch, nstep)
        out = self._buffers.get(key)
        if out is None:
            if len(self._buffers) >= _MAX_CACHED_SHAPES:
                self._buffers.pop(next(iter(self._buffers)))
            out = (
                [self.model] * batch,
                np.empty((batch, nstep, self.nstate)),
                np.empty((batch, nstep, self.nsensordata)),
            )
            self._buffers[key] = out
        return out

    def _per_rollout(self, name: str, value: object, width: int, batch: int) -> np.ndarray:
        arr = _as_float_array(name, value)
        if arr.ndim == 1:
            arr = arr[None]
        if arr.ndim != 2 or arr.shape[1] != width or arr.shape[0] not in (1, batch):
            raise InvalidValueError(
                f"{name} must have shape ({width},) or ({batch}, {width}); got {np.shape(value)}"
            )
        if arr.shape[0] != batch:
            arr = np.ascontiguousarray(np.broadcast_to(arr, (batch, width)))
        return arr

    def run(
        self,
        initial_state: object,
        controls: object,
        *,
        initial_warmstart: object = None,
        copy: bool = False,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Rolls out a batch of control sequences.

        Args:
            initial_state: mjSTATE_FULLPHYSICS state (nstate,), shared by all
                rollouts, or one per rollout (batch, nstate).
            controls: Control sequences (batch, nstep, ncontrol), one control
                vector per step.
            initial_warmstart: Optional ``qacc_warmstart`` (nv,) or (batch, nv).
            copy: Return copies instead of the evaluator's reused buffers.

        Returns:
            ``states`` (batch, nstep, nstate), the state after each step, and
            ``sensordata`` (batch, nstep, nsensordata).

        Raises:
            InvalidValueError: Wrong shapes or non-finite inputs.
            ModelError: The evaluator is closed.
        """
        if self._rollout is None:
            raise ModelError("this RolloutEvaluator is closed; create a new one")
        ctrl = _as_float_array("controls", controls)
        if (
            ctrl.ndim != 3
            or ctrl.shape[0] < 1
            or ctrl.shape[1] < 1
            or ctrl.shape[2] != self.ncontrol
        ):
            raise InvalidValueError(
                f"controls must have shape (batch >= 1, nstep >= 1, {self.ncontrol}); "
                f"got {np.shape(controls)}"
            )
        batch, nstep = ctrl.shape[:2]
        state0 = self._per_rollout("initial_state", initial_state, self.nstate, batch)
        warm = None
        if initial_warmstart is not None:
            warm = self._per_rollout("initial_warmstart", initial_warmstart, self.model.nv, batch)
        models, states, sensordata = self._outputs(batch, nstep)
        self._rollout.rollout(
            models,
            self._data,
            state0,
            ctrl,
            control_spec=self.control_spec,
            skip_checks=True,
            nstep=nstep,
            initial_warmstart=warm,
            state=states,
            sensordata=sensordata,
            chunk_size=self.chunk_size,
        )
        if copy:
            return states.copy(), sensordata.copy()
        return states, sensordata
