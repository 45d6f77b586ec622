"""Simulation layer: a batch of landers stepped by the compiled kernel, and whole drops.

:class:`LanderBatch` is what the environments build on: N independent landers, each with its
own :class:`~vrd_gym.params.LanderParams`, advanced together by one kernel call per control
step. :func:`simulate_drop` runs one passive (or ratcheted) landing and returns its metrics and,
optionally, its time history.
"""

from __future__ import annotations

import math
import warnings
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
from .physics.model import (
    TableSet,
    drum_design,
    initial_acc,
    initial_state,
    pack_params,
    stiffest_vibration,
)
from .physics.threads import Stepper

__all__ = [
    "DEFAULT_DURATION_S",
    "DEFAULT_SIM_DT",
    "ENERGY_TOLERANCE",
    "MAX_OMEGA_DT",
    "MAX_RECORDED_SAMPLES",
    "MAX_SIM_DT",
    "MAX_SUBSTEPS",
    "DropResult",
    "EnergyBalanceWarning",
    "LanderBatch",
    "SimulationError",
    "check_sim_dt",
    "energy_balance_message",
    "resolving_sim_dt",
    "simulate_batch",
    "simulate_drop",
]

#: Default integrator step [s], from the convergence study (``python -m experiments.convergence``):
#: halving it moves the peak deceleration and Y_d of every spring model, damped or not, by less
#: than 0.2 %, bottoming out on the end stop included (at 1e-4 s that case moves by up to 0.5 %).
DEFAULT_SIM_DT = 5e-5
#: Default simulated time after touchdown [s]: the deceleration, the inversion and the rebound.
DEFAULT_DURATION_S = 1.0
#: The largest integrator step [s] any simulation takes (the step-resolution check below
#: usually asks for less).
MAX_SIM_DT = 1e-2
#: The step must keep the integrator stable on the lander's stiffest vibration
#: (:func:`check_sim_dt`): ``omega_max * sim_dt`` at most this, half the leapfrog's stability
#: limit of 2 (at least 2 pi steps per period; 16 at the default step on Table 2). A step within
#: it may still be too coarse for the landing's accuracy (a fast impact on a stiff ground): the
#: energy balance after the run says so (:data:`ENERGY_TOLERANCE`).
MAX_OMEGA_DT = 1.0
#: The most substeps one :func:`simulate_drop` / :func:`simulate_batch` runs (``duration_s /
#: sim_dt``): 1e8, about ten seconds of the kernel for one lander (5000 s at the default step).
MAX_SUBSTEPS = 100_000_000
#: The most time-history samples :func:`simulate_drop` records (``duration_s / (sim_dt *
#: record_every)``): 2e5, about 50 MB (10 s after touchdown at the default step, every step).
MAX_RECORDED_SAMPLES = 200_000
#: The energy balance of a landing, ``|E_final + dissipated - E_initial|``, may be at most this
#: fraction of its initial energy ``E_initial`` (the energy at touchdown, which is also that at
#: release); beyond it the integrator did not resolve the landing and its numbers are not to
#: be trusted: :func:`simulate_drop`, :func:`simulate_batch` and the environments warn
#: (:class:`EnergyBalanceWarning`), ``vrd-gym simulate`` refuses with exit status 2. At the
#: default step the balance holds to about 1e-4.
ENERGY_TOLERANCE = 0.01


class SimulationError(RuntimeError):
    """The simulation stopped being finite (the message names the lander and its parameters)."""


class EnergyBalanceWarning(RuntimeWarning):
    """A landing's energy balance is off by more than :data:`ENERGY_TOLERANCE` of its initial
    energy (the message names the step and the error)."""


def check_sim_dt(params: LanderParams, sim_dt: float, design=None, where: str = "sim_dt") -> None:
    """ValueError unless the integrator step ``sim_dt`` [s] keeps the integrator stable on the
    stiffest vibration of a lander with ``params`` (``omega_max * sim_dt <= MAX_OMEGA_DT``, see
    :func:`~vrd_gym.physics.model.stiffest_vibration`); the message names the step, the
    stiffnesses and masses that set the vibration and the valid range of the step.
    ``design``: the lander's synthesised drum (made here when None)."""
    omega, stiffness = stiffest_vibration(params, design)
    if omega * sim_dt <= MAX_OMEGA_DT:
        return
    dt_max = MAX_OMEGA_DT / omega if omega > 0.0 and math.isfinite(omega) else 0.0
    parts = sorted(stiffness.items(), key=lambda kv: -kv[1])
    named = ", ".join(f"{k} = {v:.6g}" if k != "spring" else
                      f"the spring's steepest rate {v:.6g} N m/rad" for k, v in parts)
    raise ValueError(
        f"{where} = {sim_dt!r} s is too coarse for this lander's stiffest vibration, "
        f"omega = {omega:.6g} rad/s (period {2 * math.pi / omega * 1e3:.4g} ms) from {named} "
        f"on leg_mass_kg = {params.leg_mass_kg!r} and leg_length_m = {params.leg_length_m!r}: "
        f"the integrator needs omega * {where} <= {MAX_OMEGA_DT:g}, valid range of {where} "
        f"(0, {dt_max:.6g}] s; or softer contacts, a heavier leg"
    )


def resolving_sim_dt(params: LanderParams, sim_dt: float, design=None) -> float:
    """``sim_dt`` [s], halved as often as needed for :func:`check_sim_dt` to accept it on a
    lander with ``params`` (a study that sweeps parameters at one step takes this one where a
    lander needs a finer step)."""
    omega, _ = stiffest_vibration(params, design)
    dt = float(sim_dt)
    if not (math.isfinite(omega) and omega > 0.0):
        return dt
    while omega * dt > MAX_OMEGA_DT:
        dt *= 0.5
    return dt


def energy_balance_message(metrics: DropMetrics, sim_dt: float) -> str | None:
    """The words of an :class:`EnergyBalanceWarning` for a landing whose energy balance is
    beyond :data:`ENERGY_TOLERANCE` of its initial energy, else None."""
    e0 = metrics.energy_initial
    err = metrics.energy_balance_error
    if err <= ENERGY_TOLERANCE * abs(e0):
        return None
    return (f"the energy balance of the landing is off by {err:.4g} J, {err / abs(e0):.4g} "
            f"times its initial energy {e0:.4g} J (tolerance {ENERGY_TOLERANCE:g}): the step "
            f"sim_dt = {sim_dt:g} s does not resolve it; its metrics are not to be trusted "
            "(a smaller sim_dt does)")


def _warn_energy(metrics: Sequence[DropMetrics], sim_dt: float) -> None:
    for m in metrics:
        msg = energy_balance_message(m, sim_dt)
        if msg is not None:
            warnings.warn(msg, EnergyBalanceWarning, stacklevel=3)
            return


class LanderBatch:
    """N landers integrated together with a fixed step ``sim_dt`` [s].

    Each lander starts at its touchdown instant (the free fall is analytic). ``step`` takes the
    hinge damping [N m s/rad] and the ratchet state of every lander for the coming interval.
    """

    def __init__(self, params: Sequence[LanderParams], sim_dt: float = DEFAULT_SIM_DT):
        self._check_step(sim_dt)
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

    @staticmethod
    def _check_step(sim_dt: float) -> None:
        if isinstance(sim_dt, bool) or not (isinstance(sim_dt, (int, float, np.floating))
                                            and math.isfinite(sim_dt) and 0 < sim_dt <= MAX_SIM_DT):
            raise ValueError(
                f"sim_dt = {sim_dt!r} is outside its valid range (0, {MAX_SIM_DT:g}] s")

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
        check_sim_dt(params, self.sim_dt, design)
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
    if isinstance(duration_s, bool) or not isinstance(duration_s, (int, float, np.floating)) \
            or not (math.isfinite(duration_s) and duration_s > 0):
        raise ValueError(f"duration_s = {duration_s!r} is outside its valid range (0, inf) s")
    n = duration_s / sim_dt
    if not n <= MAX_SUBSTEPS:
        raise ValueError(
            f"duration_s = {duration_s!r} s at sim_dt = {sim_dt!r} s is {n:.6g} substeps, above "
            f"the most one simulation runs ({MAX_SUBSTEPS:.0e}); valid range of duration_s "
            f"(0, {MAX_SUBSTEPS * sim_dt:.6g}] s at this sim_dt"
        )
    return max(1, int(round(n)))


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
    only, one kernel call; at most :data:`MAX_RECORDED_SAMPLES` samples). Every argument is
    checked before anything runs (the step against the lander, :func:`check_sim_dt`; the run
    against :data:`MAX_SUBSTEPS`). Raises :class:`SimulationError` if the state goes
    non-finite; warns (:class:`EnergyBalanceWarning`) if the energy balance is beyond
    :data:`ENERGY_TOLERANCE`.
    """
    params = LanderParams() if params is None else params
    if not isinstance(params, LanderParams):
        raise ValueError(f"params must be a LanderParams or None; got {params!r}")
    LanderBatch._check_step(sim_dt)
    n_total = _steps(duration_s, sim_dt)
    if record_every is not None:
        if isinstance(record_every, bool) or not isinstance(record_every, (int, np.integer)) \
                or record_every < 1:
            raise ValueError(
                f"record_every = {record_every!r} is outside its valid range [1, inf) (an "
                "integer) or None")
        record_every = int(record_every)
        if n_total // record_every > MAX_RECORDED_SAMPLES:
            raise ValueError(
                f"duration_s = {duration_s!r} s at sim_dt = {sim_dt!r} s recorded every "
                f"{record_every} substeps is {n_total // record_every} samples, above the most "
                f"one simulation records ({MAX_RECORDED_SAMPLES}); valid range of duration_s "
                f"(0, {MAX_RECORDED_SAMPLES * record_every * sim_dt:.6g}] s (or a larger "
                "record_every)")
    batch = LanderBatch([params], sim_dt)
    damping = np.array([params.effective_hinge_damping])
    engaged = np.array([bool(ratchet)])
    if record_every is None:
        batch.step(damping, engaged, n_total)
        batch.check_finite()
        result = DropResult(params, batch.metrics(0))
        _warn_energy([result.metrics], sim_dt)
        return result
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
    metrics = batch.metrics(0)
    _warn_energy([metrics], sim_dt)
    return DropResult(
        params,
        metrics,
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
    """Simulate many passive landings in one batched kernel call; returns their metrics (warns,
    :class:`EnergyBalanceWarning`, if one's energy balance is beyond :data:`ENERGY_TOLERANCE`)."""
    LanderBatch._check_step(sim_dt)
    n_total = _steps(duration_s, sim_dt)
    batch = LanderBatch(params, sim_dt)
    damping = np.array([p.effective_hinge_damping for p in params])
    engaged = np.broadcast_to(np.asarray(ratchet, dtype=bool), (len(params),)).copy()
    batch.step(damping, engaged, n_total)
    batch.check_finite()
    metrics = batch.all_metrics()
    _warn_energy(metrics, sim_dt)
    return metrics
