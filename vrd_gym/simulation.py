"""Simulation layer: a batch of landers stepped by the compiled kernel, and whole drops.

:class:`LanderBatch` is what the environments build on: N independent landers, each with its
own :class:`~vrd_gym.params.LanderParams`, advanced together by one kernel call per control
step. :func:`simulate_drop` runs one passive (or ratcheted) landing and returns its metrics and,
optionally, its time history.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .params import LanderParams, ParamsCache
from .physics import kernel as K
from .physics.kernel import Acc, Par, State
from .physics.metrics import (
    N_DROP_CONSTANTS,
    DropMetrics,
    dissipated,
    drop_constants,
    metrics_from_acc,
)
from .physics.model import TableSet, drum_design, initial_acc, initial_state, pack_params
from .physics.threads import Stepper

__all__ = [
    "DEFAULT_DURATION_S",
    "DEFAULT_SIM_DT",
    "DropResult",
    "LanderBatch",
    "SimulationError",
    "simulate_batch",
    "simulate_drop",
]

#: Default integrator step [s], from the convergence study (``python -m experiments.convergence``):
#: halving it moves the peak deceleration and Y_d of every spring model, damped or not, by less
#: than 0.2 %, bottoming out on the end stop included (at 1e-4 s that case moves by up to 0.5 %).
DEFAULT_SIM_DT = 5e-5
#: Default simulated time after touchdown [s]: the deceleration, the inversion and the rebound.
DEFAULT_DURATION_S = 1.0


class SimulationError(RuntimeError):
    """The simulation stopped being finite (the message names the lander and its parameters)."""


class LanderBatch:
    """N landers integrated together with a fixed step ``sim_dt`` [s].

    Each lander starts at its touchdown instant (the free fall is analytic). ``step`` takes the
    hinge damping [N m s/rad] and the ratchet state of every lander for the coming interval.
    """

    def __init__(self, params: Sequence[LanderParams], sim_dt: float = DEFAULT_SIM_DT):
        if not (isinstance(sim_dt, (int, float)) and math.isfinite(sim_dt) and 0 < sim_dt <= 1e-2):
            raise ValueError(f"sim_dt = {sim_dt!r} is outside its valid range (0, 0.01] s")
        if len(params) == 0:
            raise ValueError("params must hold at least one LanderParams")
        self.sim_dt = float(sim_dt)
        self.tables = TableSet()
        n = len(params)
        self.params: list[LanderParams] = list(params)
        self.param_rows = np.zeros((n, K.N_PARAMS))
        self.state = np.zeros((n, len(State)))
        self.state0 = np.zeros((n, len(State)))
        self.acc = np.zeros((n, K.N_ACC))
        self.energy0 = np.zeros(n)
        self.damping = np.zeros(n)  # hinge damping of the last step [N m s/rad]
        self._ctrl = np.zeros((n, len(K.Ctrl)))  # the kernel's control rows
        self._ctrl[:, K.Ctrl.ACTIVE] = 1.0
        self.stepper = Stepper()  # one thread or several, whichever is faster (same results)
        self._energy = np.zeros((n, len(K.Energy)))
        self.drop_constants = np.zeros((n, N_DROP_CONSTANTS))  # the metrics' per-drop constants
        self._table_of = [0] * n  # each lander's row of ``tables`` (acquired, released at reset)
        # what a reset with a LanderParams object gives, so that resetting to a repeated
        # parameter set (a fixed domain) costs a few row copies
        self._touchdown_of = ParamsCache(self._touchdown)
        for i, p in enumerate(params):
            self.reset_one(i, p)

    @property
    def n(self) -> int:
        return self.state.shape[0]

    def reset_one(self, i: int, params: LanderParams) -> None:
        """Put lander ``i`` at its touchdown instant with new parameters."""
        row, s0, state, acc, energy0, damping, constants, design = self._touchdown_of(params)
        # the drum's row now (a cached touchdown's row may have been reused since)
        table = self.tables.acquire(design)
        self.tables.release(self._table_of[i])
        self._table_of[i] = table
        self.params[i] = params
        self.drop_constants[i] = constants
        self.param_rows[i] = row
        self.param_rows[i, Par.TABLE] = table
        self.state0[i] = s0
        self.state[i] = state
        self.acc[i] = acc
        self.energy0[i] = energy0
        self.damping[i] = damping

    def _touchdown(self, params: LanderParams) -> tuple:
        """The parameter row, the touchdown state (exact, and as the integrator stores it), the
        fresh accumulators, the initial energy and the drum design of a lander with ``params``."""
        design = drum_design(params)
        row = pack_params(params, self.tables.row_for(design))[None, :]
        s0 = initial_state(params)
        state = s0[None, :].copy()
        damping = np.array([params.effective_hinge_damping])
        energy = np.zeros((1, len(K.Energy)))
        K.energy_batch(state, row, self.tables.array, damping, 0.0, energy)
        K.start_leapfrog(state, row, self.tables.array, damping, self.sim_dt)
        return (row[0], s0, state[0], initial_acc(s0), float(energy.sum()),
                float(damping[0]), drop_constants(params), design)

    def step(self, damping: np.ndarray, ratchet: np.ndarray, n_substeps: int) -> None:
        """Advance every lander by ``n_substeps * sim_dt`` seconds with the hinge damping
        ``damping`` [N m s/rad] and the ratchet engaged where ``ratchet``."""
        self.set_controls(damping, ratchet)
        self.advance(n_substeps)

    def set_controls(self, damping: np.ndarray, ratchet: np.ndarray) -> None:
        """The hinge damping [N m s/rad] and ratchet of the coming steps (see :meth:`advance`)."""
        self.damping[:] = damping
        self._ctrl[:, K.Ctrl.DAMPING] = damping
        self._ctrl[:, K.Ctrl.RATCHET] = ratchet

    def advance(self, n_substeps: int) -> None:
        """Advance every lander by ``n_substeps * sim_dt`` seconds with the controls set last."""
        K.step_ctrl(self.state, self.acc, self.param_rows, self.tables.array, self._ctrl,
                    int(n_substeps), self.sim_dt, self.stepper)

    def check_finite(self) -> None:
        bad = np.flatnonzero(self.acc[:, Acc.NONFINITE])
        if bad.size:
            i = int(bad[0])
            raise SimulationError(
                f"lander {i} became non-finite at t = {self.acc[i, Acc.T]:.6g} s after touchdown "
                f"(sim_dt = {self.sim_dt:g} s); its parameters: {self.params[i].to_dict()}. "
                "A smaller sim_dt or less extreme parameters keep it finite."
            )

    def energies(self) -> np.ndarray:
        """(N, 3): kinetic, gravitational and elastic energy now [J] (columns ``kernel.Energy``)."""
        K.energy_batch(self.state, self.param_rows, self.tables.array, self.damping, self.sim_dt,
                       self._energy)
        return self._energy.copy()

    def metrics(self, i: int) -> DropMetrics:
        e_now = float(self.energies()[i].sum())
        return metrics_from_acc(self.params[i], self.acc[i], self.state0[i], self.energy0[i], e_now)

    def all_metrics(self) -> list[DropMetrics]:
        e = self.energies().sum(1)
        return [
            metrics_from_acc(p, self.acc[i], self.state0[i], self.energy0[i], float(e[i]))
            for i, p in enumerate(self.params)
        ]


@dataclass(frozen=True)
class DropResult:
    """One drop: its metrics and, when recorded, its time history (arrays over time)."""

    params: LanderParams
    metrics: DropMetrics
    time: np.ndarray | None = None  # from release [s]
    y: np.ndarray | None = None  # chassis height [m]
    vy: np.ndarray | None = None  # chassis velocity [m/s]
    phi: np.ndarray | None = None  # leg deflection [rad]
    vphi: np.ndarray | None = None  # [rad/s]
    acceleration: np.ndarray | None = None  # kinematic y_G'' over each recorded interval [m/s^2]
    ground_force: np.ndarray | None = None  # [N]
    energy_error: np.ndarray | None = None  # energy + dissipated - initial [J]


def _steps(duration_s: float, sim_dt: float) -> int:
    if not (math.isfinite(duration_s) and duration_s > 0):
        raise ValueError(f"duration_s = {duration_s!r} is outside its valid range (0, inf) s")
    return max(1, int(round(duration_s / sim_dt)))


def simulate_drop(
    params: LanderParams | None = None,
    *,
    sim_dt: float = DEFAULT_SIM_DT,
    duration_s: float = DEFAULT_DURATION_S,
    ratchet: bool = False,
    record_every: int | None = 10,
) -> DropResult:
    """Simulate one landing of ``params`` (Table 2 by default) for ``duration_s`` after touchdown.

    ``ratchet=True`` engages the ratchet from touchdown on (the leg compresses but never
    returns). ``record_every`` substeps a sample of the time history is kept (``None``: metrics
    only, one kernel call). Raises :class:`SimulationError` if the state goes non-finite.
    """
    params = LanderParams() if params is None else params
    batch = LanderBatch([params], sim_dt)
    n_total = _steps(duration_s, sim_dt)
    damping = np.array([params.effective_hinge_damping])
    engaged = np.array([ratchet])
    if record_every is None:
        batch.step(damping, engaged, n_total)
        batch.check_finite()
        return DropResult(params, batch.metrics(0))
    if int(record_every) < 1:
        raise ValueError(f"record_every = {record_every!r} is outside its valid range [1, inf)")
    record_every = int(record_every)
    n_rec = n_total // record_every
    # each sample keeps the lander's rows; the history's columns are taken from them at the end
    states = np.empty((n_rec + 1, len(State)))
    accs = np.empty((n_rec + 1, K.N_ACC))
    energy = np.empty(n_rec + 1)

    def sample(k: int) -> None:
        states[k] = batch.state[0]
        accs[k] = batch.acc[0]
        energy[k] = batch.energies()[0].sum()

    batch.set_controls(damping, engaged)
    sample(0)
    for k in range(1, n_rec + 1):
        batch.advance(record_every)
        sample(k)
    rest = n_total - n_rec * record_every
    if rest:
        batch.advance(rest)
    batch.check_finite()
    a = accs.T  # a[column]: that accumulator over the samples
    acceleration = a[Acc.ACC].copy()
    acceleration[0] = 0.0  # (no interval before the first sample)
    return DropResult(
        params,
        batch.metrics(0),
        time=params.touchdown_time_s + a[Acc.T],
        y=states[:, State.Y],
        vy=states[:, State.VY],
        phi=states[:, State.PHI],
        vphi=states[:, State.VPHI],
        acceleration=acceleration,
        ground_force=a[Acc.FN].copy(),
        energy_error=energy + dissipated.py_func(a) - batch.energy0[0],
    )


def simulate_batch(
    params: Sequence[LanderParams],
    *,
    sim_dt: float = DEFAULT_SIM_DT,
    duration_s: float = DEFAULT_DURATION_S,
    ratchet: bool | Sequence[bool] = False,
) -> list[DropMetrics]:
    """Simulate many passive landings in one batched kernel call; returns their metrics."""
    batch = LanderBatch(params, sim_dt)
    damping = np.array([p.effective_hinge_damping for p in params])
    engaged = np.broadcast_to(np.asarray(ratchet, dtype=bool), (len(params),)).copy()
    batch.step(damping, engaged, _steps(duration_s, sim_dt))
    batch.check_finite()
    return batch.all_metrics()
