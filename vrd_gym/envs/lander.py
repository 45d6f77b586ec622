"""The single-lander Gymnasium environment, ``vrd_gym/VRDLander-v0``."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np

from ..params import LanderParams
from ..physics import kernel as K
from ..simulation import DEFAULT_SIM_DT, LanderBatch, SimulationError
from . import _step as S
from ._config import (
    DEFAULT_C_MAX,
    DEFAULT_C_MIN,
    DEFAULT_CTRL_DT,
    DEFAULT_MAX_EPISODE_STEPS,
    DEFAULT_SETTLE_CLEARANCE,
    DEFAULT_SETTLE_ENERGY_FRACTION,
    DEFAULT_SETTLE_TIME,
    DEFAULT_WEIGHTS,
    EnvConfig,
    coerce_actions,
)
from ._env_base import LanderEnvBase
from .domain import DomainSpec
from .render import LanderRenderer

# the row columns a step reads, as plain ints (an enum member's lookup costs ~0.1 us a step)
_STATUS, _TERM, _TRUNC = int(S.EnvRow.STATUS), int(S.EnvRow.TERM), int(S.EnvRow.TRUNC)

__all__ = ["VRDLanderEnv"]

_FLOAT_ACTIONS = (np.dtype(np.float32), np.dtype(np.float64))


# (gym.Env named as a direct base too: clients such as skrl tell a Gymnasium env by its class's
# direct bases)
class VRDLanderEnv(LanderEnvBase, gym.Env[np.ndarray, np.ndarray]):
    """
    ## Description

    The soft landing of a small lander on legs with a Variable Radius Drum (VRD), after Seriani,
    "A New Mechanism for Soft Landing in Robotic Space Exploration". Each leg is a hinged strut
    whose rotation winds a cable on a drum of varying radius against a spring, synthesised so
    that the foot force stays constant over the stroke; the model is the paper's one-third
    lander (one leg carrying a third of the chassis) on a spring-damper ground with Coulomb
    friction. The hinge has a semi-active damper and a ratchet that the agent commands.

    One episode is one landing. The lander falls (analytically) until its foot touches the
    ground; from that instant the agent acts every `ctrl_dt` seconds (1 ms by default), each
    step integrating `ctrl_dt / sim_dt` substeps of the physics (20 with the core's default
    `sim_dt` of 5e-5 s, the step of its convergence study), through the
    deceleration, the inversion point (the chassis at standstill) and the rebound, until the
    lander has settled, crashed or the time limit passes. The goal is the paper's: stop the
    chassis with the lowest peak deceleration that the stroke allows, without bottoming out and
    without bouncing back.

    With the Table 2 defaults the passive VRD leg bottoms out (the drum is synthesised for the
    touchdown kinetic energy only, not for the chassis' weight over the stroke) and bounces back
    about 0.5 m; a damping of roughly 0.05-0.1 N m s/rad and the ratchet prevent both.

    ## Action Space

    The action is an `ndarray` of shape `(2,)`, `Box(-1, 1, (2,), float32)`:

    | Num | Action           | Meaning                                                              |
    |-----|------------------|----------------------------------------------------------------------|
    | 0   | damping command  | hinge damping `c_min + (a + 1) / 2 * (c_max - c_min)` [N m s/rad]     |
    | 1   | ratchet command  | the ratchet is engaged while `a > 0`: the leg may compress, not extend |

    The damper's command adds to the leg's passive hinge damping (`hinge_damping_Nms_per_rad`
    of the episode's parameters, 0.01 N m s/rad in Table 2, 0 when `damped=False`).
    `action_mode` selects what is commanded: `"damping+ratchet"` (default) both,
    `"damping"` only the damper (component 1 is ignored, the ratchet stays free), `"ratchet"`
    only the ratchet (component 0 is ignored, the damper holds `c_min`).

    **Actions outside the space** are clipped to it, as in Gymnasium's continuous control
    environments (`LunarLander` with `continuous=True`, `MountainCarContinuous`): a damping
    command beyond +-1 acts as +-1, any positive ratchet command engages the ratchet. The
    action may be any array (or sequence) of shape `(2,)` of real numbers, of any float or
    integer dtype, a strided view included; one of another shape (it is never reshaped), of
    bool, complex, string or object dtype, or non-finite, raises `ValueError` naming `action`,
    what was given and what is expected.

    **Default damping range.** `c_min = 0` (damper open). `c_max = 0.2 N m s/rad` is the damping
    with which the damper alone could supply, at the instant of touchdown, the whole foot force
    of the best constant deceleration of the heaviest and fastest Table 5 landing: the force is
    `F = (m/3) (a* + g)` with `a* = v^2 / (2 Y)`, the leg turns at `v / (s cos theta_0)`, and
    the lever arm is `s cos theta_0`, so `c = F (s cos theta_0)^2 / v`. With `m = 1.88 kg`,
    `g = 11.77 m/s^2`, `H = 0.5 m` this is 0.18 N m s/rad (0.078 for Table 2).

    ## Observation Space

    The observation is a float32 `ndarray` of what a real lander can measure, normalised by
    fixed scales so that every value stays within the bounds (a value beyond them saturates, as
    a sensor at the end of its range does; the bounds are generous and are reached only in
    extreme conditions):

    | Num | Observation                                  | Scale (value / scale) | Min | Max |
    |-----|----------------------------------------------|-----------------------|-----|-----|
    | 0   | hinge (chassis) height above the ground      | 0.25 m                | -10 | 10  |
    | 1   | vertical velocity of the chassis (up > 0)    | 5 m/s                 | -10 | 10  |
    | 2   | payload accelerometer: `y'' + g` (up > 0), mean over the last step | 100 m/s^2 | -10 | 10 |
    | 3   | leg deflection from its touchdown angle      | full stroke angle     | -10 | 10  |
    | 4   | leg deflection rate                          | 50 rad/s              | -10 | 10  |
    | 5   | foot contact (the foot presses the ground)   | 0 or 1                | 0   | 1   |
    | 6   | ratchet engaged during the last step         | 0 or 1                | 0   | 1   |
    | 7   | commanded damping in force                   | `c_max`               | 0   | 10  |
    | 8   | time since touchdown                         | 1 s                   | 0   | 10  |

    With `observe_params=True` five privileged values follow (the episode's parameters, which
    a real lander would not know exactly), each clipped to [0, 10]:

    | Num | Observation                      | Scale        |
    |-----|----------------------------------|--------------|
    | 9   | chassis mass `m` (whole lander)  | 1 kg         |
    | 10  | gravity                          | 9.81 m/s^2   |
    | 11  | ground stiffness                 | 4000 N/m     |
    | 12  | ground friction coefficient      | 1            |
    | 13  | touchdown speed                  | 5 m/s        |

    `sensor_noise` adds Gaussian noise (standard deviation in the normalised units, drawn from
    the environment's `np_random`) to the five continuous sensors 0-4 (a number), or to each
    of the nine channels (a sequence of nine), after which the values saturate at the bounds.

    ## Rewards

    The return of an episode is exactly minus a weighted sum of the paper's landing metrics
    of that episode, as reported by the physics core (`vrd_gym.physics.metrics.DropMetrics`):

        return = -( w_peak    * peak_over_best
                  + w_rebound * rebound_height / available_stroke
                  + w_bottom  * bottomed_out
                  + w_crash   * crashed )

    * `peak_over_best`: the peak deceleration of the chassis over the whole episode (secondary
      impacts after a bounce included) divided by the best possible deceleration
      `v^2 / (2 Y_available)`, the lowest constant deceleration that stops this drop within the
      full available stroke (Eq 30 with the available stroke). The normaliser depends on the
      drop only, so a policy that uses less stroke does not look better.
    * `rebound_height / available_stroke`: the highest the chassis rises above its inversion
      point afterwards, in strokes.
    * `bottomed_out`: 1 if the leg passed its full stroke (the end stop acted).
    * `crashed`: 1 if the chassis reached the ground.

    The weights are constructor arguments (defaults 1, 1, 1, 10). Each step's reward is the
    increment of these running quantities (`reward_t = -(w . (Q_t - Q_{t-1}))`, `Q_0 = 0`), so
    the rewards add up to the return above (to float rounding) and arrive when they are
    earned: a step that raises the peak deceleration is penalised in that step. The `info` of
    the last step carries the metrics and their combination (`episode_return`).

    ## Starting State

    The foot touching the ground at the end of the analytic free fall: the leg at rest
    (deflection 0), the chassis at `s sin(-theta_0)` above the ground moving down at the
    touchdown speed `sqrt(2 g H)` (or the given touchdown velocity). The physical parameters are
    drawn at every reset from the domain with the environment's `np_random`:

    * `domain="nominal"`: Table 2 of the paper (nothing drawn).
    * `domain="table5"`: the ranges of Table 5, uniformly: chassis mass 0.47-1.88 kg, gravity
      0.98-11.77 m/s^2, ground stiffness 2000-8000 N/m, ground friction 0-0.6.
    * `domain="bodies"`: the gravity of one of `vrd_gym.GRAVITY_PRESETS`, uniformly.
    * a mapping of `LanderParams` field names to a value (fixed), a `(low, high)` pair (a
      tuple or a two-element list: uniform) or `{"choices": [...]}` (a uniform choice), e.g.
      `{"lander_mass_kg": (0.5, 1.5), "gravity_m_s2": {"choices": ["mars", "moon"]}}`.

    `drop_height` [m] or `touchdown_velocity` [m/s] (a value or a `(low, high)` range), `spring`
    and `damped` apply on top of the domain. `reset(options=...)` takes a mapping of the same
    form that fixes (or redraws) any parameter for that one episode, and `"params"`, a complete
    `LanderParams` to use for it. The episode's parameters are `env.unwrapped.params`.

    ## Episode End

    1. Termination, settled: after the inversion point, with the foot on (or within
       `settle_clearance` = 1 cm above) the ground, the lander's kinetic energy has stayed below
       `settle_energy_fraction` (1 %) of its touchdown kinetic energy for `settle_time` (0.1 s).
    2. Termination, crash: the chassis (the hinge) reached the ground.
    3. Truncation: `max_episode_steps` control steps (1500, 1.5 s at the default `ctrl_dt`,
       registered as the time limit of `VRDLander-v0`): long enough for the deceleration, a
       passive lander's full rebound flight on Earth and its secondary impact.

    The `info` of the last step of an episode (terminated or truncated) holds every field of
    `DropMetrics` under its own name (floats, and bools for its flags), plus the environment's
    own keys; other steps return an empty `info`. The info never holds NaN: a metric that is
    undefined in the episode (NaN in `DropMetrics`) is `inf` (`vrd_gym.envs._config.NEVER`):

    | Key | Meaning | `inf` when |
    |-----|---------|------------|
    | `inversion_time`, `deceleration_time` | the inversion point, from release / touchdown [s] | the chassis never stopped moving down (`inverted` False) |
    | `bottom_out_time` | the first bottom-out, since touchdown [s] | it never bottomed out (`bottomed_out` False) |
    | `theoretical_best` | Eq 30, `v^2 / (2 Y_d)` [m/s^2] | no deceleration space (`Y_d <= 0`) |
    | `eta_E_eff`, `eps_peak_vs_theoretical`, `eps_eta_vs_theoretical` | Eqs 4 and 34 | no deceleration in the stroke, or no `theoretical_best` |
    | every other `DropMetrics` field | as documented there (SI units) | never |
    | `rebound_over_stroke` | `rebound_height / available_stroke`: the rebound term of the return | never |
    | `settled` | the episode ended settled (see above) | (a bool) |
    | `is_success` | neither bottomed out nor crashed | (a bool) |
    | `friction_locked` | the foot stuck by friction and the leg could not compress: ground friction above the foot's sticking ratio (at most `cot(abs(theta_0))`, docs/model.md §10); the leg turned less than 2 % of its stroke although the foot's load beat the spring's preload. No command of the damper or the ratchet changes such a landing | (a bool) |
    | `episode_return` | minus the weighted metrics: what the episode's rewards add up to | never |

    An episode whose energy balance is off by more than `vrd_gym.simulation.ENERGY_TOLERANCE`
    (1 %) of its initial energy logs a warning (once per configuration); `sim_dt` is checked
    up front against the stiffest vibration of every lander the domain gives
    (`vrd_gym.simulation.check_sim_dt`), so that this does not happen at the default step.
    The environment truncates itself at its own `max_episode_steps` so that this `info` is
    there; when overriding the time limit, pass `max_episode_steps` as an environment argument
    (`gymnasium.make("vrd_gym/VRDLander-v0", max_episode_steps=M)` sets the wrapper's limit only:
    the episode is then cut at `M` steps without the metrics; they remain available from
    `env.unwrapped.episode_info()`).

    ## Arguments

    ```python
    >>> import gymnasium as gym
    >>> import vrd_gym
    >>> env = gym.make("vrd_gym/VRDLander-v0", domain="table5", observe_params=True)
    >>> obs, info = env.reset(seed=1, options={"gravity_m_s2": "mars"})
    >>> obs.shape
    (14,)

    ```

    | Parameter                | Type                     | Default             | Description |
    |--------------------------|--------------------------|---------------------|-------------|
    | `render_mode`            | str or None              | `None`              | `"rgb_array"` (uint8 frames), `"human"` (a window, a frame per step at 50 fps: 20x slow motion) |
    | `config`                 | EnvConfig or None        | `None`              | every setting below as one `vrd_gym.envs.EnvConfig` (then leave the keywords below at their defaults) |
    | `action_mode`            | str                      | `"damping+ratchet"` | also `"damping"`, `"ratchet"` |
    | `spring`                 | str or None              | `None` (`"vrd"`)    | one of `vrd_gym.SPRING_MODELS` |
    | `damped`                 | bool or None             | `None` (True)       | the passive hinge damping of Table 2 is present |
    | `domain`                 | str or mapping           | `"nominal"`         | see Starting State |
    | `drop_height`            | float, (low, high), None | `None` (0.5 m)      | foot height at release [m], above 0 |
    | `touchdown_velocity`     | float, (low, high), None | `None`              | touchdown speed [m/s], instead of `drop_height`; (0, 100] |
    | `params`                 | LanderParams or None     | `None` (Table 2)    | the parameters the domain starts from |
    | `c_min`, `c_max`         | float                    | 0.0, 0.2            | commanded damping range [N m s/rad], `0 <= c_min < c_max <= 10` |
    | `ctrl_dt`                | float                    | 1e-3                | control interval [s] |
    | `sim_dt`                 | float                    | 5e-5                | physics step [s], (0, 0.01]; `ctrl_dt` must be a multiple (at most 100 000 substeps) and the step must resolve the lander (`vrd_gym.simulation.check_sim_dt`) |
    | `w_peak`, `w_rebound`, `w_bottom`, `w_crash` | float | 1, 1, 1, 10      | reward weights, in [0, 1e6] (penalties) |
    | `observe_params`         | bool                     | `False`             | append the privileged parameters |
    | `sensor_noise`           | float or 9 floats        | 0.0                 | noise standard deviation (normalised units), in [0, 10] |
    | `settle_time`            | float                    | 0.1                 | [s], in [0, 86400], see Episode End |
    | `settle_energy_fraction` | float                    | 0.01                | in [0, 1], see Episode End |
    | `settle_clearance`       | float                    | 0.01                | [m], in [0, 1], see Episode End |
    | `max_episode_steps`      | int or None              | 1500                | the environment's own step limit (None: none) |
    | `damper_time_constant`   | float                    | 0.0 (off)           | the damper's first-order lag [s], [0, 1]: the damping in force follows the command (the lag's state advanced exactly over each step, its mean over the step held); `VRDPlanarLanderEnv` documents the model and its sources (on there, 10 ms) |
    | `ratchet_delay`          | float                    | 0.0 (off)           | the ratchet pawl's engagement delay [s], [0, 1], rounded up to whole control steps; it lifts at once (5 ms by default in `VRDPlanarLanderEnv`) |

    Invalid arguments raise `ValueError` naming the argument, its value and its valid range
    (`reset(options=...)` likewise: a mapping, or None). The settings can be given as one
    object instead, `VRDLanderEnv(config=EnvConfig(domain="table5"))` (the same arguments,
    validated once; `vrd_gym.envs.EnvConfig`), but not both ways at once. The channels of the
    observation by name, with their scales, are `env.unwrapped.observation_layout`
    (`vrd_gym.envs.ObservationLayout`: `decode(obs)` gives the physical values by name).

    ## Vectorized environment

    `VRDLanderVectorEnv` (the registered `vector_entry_point`) steps N landers in one compiled
    call, each with its own domain draws, with next-step autoreset; it is bitwise identical to N
    of these environments seeded `seed, seed + 1, ...`. `vrd_gym.sb3.make_vec_env` gives a
    stable-baselines3 `VecEnv` on the same batched kernel.

    ```python
    >>> envs = gym.make_vec("vrd_gym/VRDLander-v0", num_envs=3)
    >>> envs
    VRDLanderVectorEnv(vrd_gym/VRDLander-v0, num_envs=3)

    ```

    ## Version History

    * v0: Initial version.
    """  # noqa: E501 (the Markdown tables of the Gymnasium docstring sections: a row cannot wrap)

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 50}
    _env_id = "vrd_gym/VRDLander-v0"

    def __init__(
        self,
        render_mode: str | None = None,
        *,
        config: EnvConfig | None = None,
        action_mode: str = "damping+ratchet",
        spring: str | None = None,
        damped: bool | None = None,
        domain: DomainSpec = "nominal",
        drop_height: float | tuple[float, float] | None = None,
        touchdown_velocity: float | tuple[float, float] | None = None,
        params: LanderParams | None = None,
        c_min: float = DEFAULT_C_MIN,
        c_max: float = DEFAULT_C_MAX,
        ctrl_dt: float = DEFAULT_CTRL_DT,
        sim_dt: float = DEFAULT_SIM_DT,
        w_peak: float = DEFAULT_WEIGHTS["w_peak"],
        w_rebound: float = DEFAULT_WEIGHTS["w_rebound"],
        w_bottom: float = DEFAULT_WEIGHTS["w_bottom"],
        w_crash: float = DEFAULT_WEIGHTS["w_crash"],
        observe_params: bool = False,
        sensor_noise: float | Sequence[float] = 0.0,
        settle_time: float = DEFAULT_SETTLE_TIME,
        settle_energy_fraction: float = DEFAULT_SETTLE_ENERGY_FRACTION,
        settle_clearance: float = DEFAULT_SETTLE_CLEARANCE,
        max_episode_steps: int | None = DEFAULT_MAX_EPISODE_STEPS,
        damper_time_constant: float = 0.0,
        ratchet_delay: float = 0.0,
    ):
        self._set_render_mode(render_mode)
        self.config = EnvConfig.resolve(
            config, action_mode=action_mode, spring=spring, damped=damped, domain=domain,
            drop_height=drop_height, touchdown_velocity=touchdown_velocity, params=params,
            c_min=c_min, c_max=c_max, ctrl_dt=ctrl_dt, sim_dt=sim_dt, w_peak=w_peak,
            w_rebound=w_rebound, w_bottom=w_bottom, w_crash=w_crash,
            observe_params=observe_params, sensor_noise=sensor_noise, settle_time=settle_time,
            settle_energy_fraction=settle_energy_fraction, settle_clearance=settle_clearance,
            max_episode_steps=max_episode_steps, damper_time_constant=damper_time_constant,
            ratchet_delay=ratchet_delay,
        )
        cfg = self.config
        self.action_space = cfg.action_space()
        self.observation_space = cfg.observation_space()
        self.params: LanderParams = cfg.domain.fixed_params
        self._batch = LanderBatch([self.params], cfg.sim_dt)
        self._f = np.zeros((1, S.N_F))
        cfg.fill_row(self._f[0], self.params)
        self._row = self._f[0]
        self._bind()
        self._obs_dim = cfg.obs_dim
        self._noise = cfg.sensor_noise
        self._done = False
        self._warned_done = False
        self._renderer: LanderRenderer | None = None
        self._view_height = 1.0

    def _bind(self) -> None:
        b = self._batch
        self._state, self._acc, self._prow, self._tables = (
            b.state, b.acc, b.param_rows, b.tables.array
        )

    # --------------------------------------------------------------------------- API --
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        cfg = self.config
        self.params = cfg.domain.sample(self.np_random, options)
        self._batch.reset_one(0, self.params)
        self._bind()  # a new drum design may have grown the table array
        cfg.fill_row(self._row, self.params)
        obs = np.empty(self._obs_dim, np.float32)
        S.reset_obs(self._state, self._acc, self._f, 0, obs)
        if self._noise is not None:
            cfg.add_noise(obs, self.np_random)
        self._done = False
        self._warned_done = False
        p = self.params
        y_td = float(self._batch.state0[0, 0])
        self._view_height = min(max(y_td + min(p.effective_drop_height_m, 1.0) + 0.15, 0.45), 1.4)
        if self.render_mode == "human":
            self.render()
        return obs, {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, SupportsFloat, bool, bool, dict]:
        if type(action) is not np.ndarray or action.shape != (2,) or (
            action.dtype not in _FLOAT_ACTIONS
        ) or not action.flags.c_contiguous:
            action = coerce_actions(action, (2,), "action")
        obs = np.empty(self._obs_dim, np.float32)
        reward = S.step_one(self._state, self._acc, self._prow, self._tables, self._f, action, obs)
        row = self._row
        if row[_STATUS] != 0.0:
            self._raise_status()
        terminated = row[_TERM] != 0.0
        truncated = row[_TRUNC] != 0.0
        if self._noise is not None:
            self.config.add_noise(obs, self.np_random)
        if self.render_mode == "human":
            self.render()
        if terminated or truncated or self._done:
            return obs, reward, bool(terminated), bool(truncated), self._last_step_info()
        return obs, reward, False, False, {}

    # ---------------------------------------------------------------------- extras --
    def episode_info(self) -> dict[str, Any]:
        """Every metric of the episode so far (what the last step's ``info`` holds)."""
        return self.config.episode_info(self._batch, self._f, 0)

    @property
    def state(self) -> np.ndarray:
        """The physical state (y [m], y' [m/s], varphi [rad], varphi' [rad/s]), a copy."""
        return self._state[0].copy()

    # ---------------------------------------------------------------------- helpers --
    def _raise_status(self) -> None:
        if self._row[S.EnvRow.STATUS] == 2.0:
            self._row[S.EnvRow.STATUS] = 0.0
            raise ValueError("action must be finite (the damping and the ratchet commands)")
        self._batch.check_finite()
        raise SimulationError("the lander's state stopped being finite")

    def _frame(self) -> np.ndarray:
        if self._renderer is None:
            self._renderer = LanderRenderer()
        st = self._state[0]
        acc = self._acc[0]
        row = self._row
        limit = self.config.max_episode_steps or 10_000
        span = row[S.EnvRow.CMAX] - row[S.EnvRow.CMIN]
        return self._renderer.draw(
            self.params,
            float(st[K.State.Y]),
            float(st[K.State.PHI]),
            ground_force=float(acc[K.Acc.FN]),
            peak_ground_force=max(float(acc[K.Acc.PEAK_FN]), 0.0),
            damping_fraction=float((row[S.EnvRow.C_NOW] - row[S.EnvRow.CMIN]) / span),
            ratchet=bool(row[S.EnvRow.RATCHET_NOW]),
            time_fraction=float(acc[K.Acc.T] / (limit * self.config.ctrl_dt)),
            view_height_m=self._view_height,
        )
