"""The single planar-lander Gymnasium environment, ``vrd_gym/VRDPlanarLander-v0``."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np

from ...params_planar import PlanarLanderParams
from ...simulation_planar import DEFAULT_PLANAR_SIM_DT
from .._config import DEFAULT_C_MAX, DEFAULT_C_MIN, DEFAULT_CTRL_DT, coerce_actions
from .._env_base import LanderEnvBase
from ..domain import DomainSpec
from .config import (
    DEFAULT_DAMPER_TIME_CONSTANT_S,
    DEFAULT_DEPARTURE_HEIGHT_M,
    DEFAULT_PLANAR_MAX_EPISODE_STEPS,
    DEFAULT_PLANAR_SENSOR_NOISE,
    DEFAULT_PLANAR_WEIGHTS,
    DEFAULT_RATCHET_DELAY_S,
    PlanarEnvConfig,
)
from .core import PlanarCore
from .render import PlanarRenderer, frame_of

__all__ = ["VRDPlanarLanderEnv"]

_FLOAT_ACTIONS = (np.dtype(np.float32), np.dtype(np.float64))
_NO_SKIP = np.zeros(1, dtype=np.bool_)


# (gym.Env named as a direct base too: clients such as skrl tell a Gymnasium env by its class's
# direct bases)
class VRDPlanarLanderEnv(LanderEnvBase, gym.Env[np.ndarray, np.ndarray]):
    """
    ## Description

    The landing of the paper's three-legged lander (Seriani, "A New Mechanism for Soft Landing
    in Robotic Space Exploration") on sloping ground, with per-leg semi-active control. The
    physics is the planar (3 d.o.f.) core, ``vrd_gym.simulation_planar`` (docs/planar_model.md):
    the chassis moves in the vertical plane of symmetry that holds leg 1 (horizontal and
    vertical position, pitch), legs 2 and 3 move as mirror images of each other, every force of
    legs 2-3 taken in 3D, each leg the paper's VRD leg (spring models A-D, hinge damper,
    ratchet, end stop), the feet and the chassis' corners in contact with a sloping ground.

    One episode is one landing. The lander falls (analytically) until its first foot touches
    the ground; from that instant the agent acts every `ctrl_dt` seconds (1 ms), each step
    integrating `ctrl_dt / sim_dt` substeps (50 at the planar core's `sim_dt` of 2e-5 s). Where
    the one-third model asks only how hard to brake, here the lander can slide, bounce away in
    low gravity or tip over: which leg to soften, which to lock and when decides it.

    ## Action Space

    `Box(-1, 1, (4,), float32)`:

    | Num | Action                 | Meaning                                                        |
    |-----|------------------------|----------------------------------------------------------------|
    | 0   | damping command, leg 1 | commanded hinge damping `c_min + (a + 1) / 2 (c_max - c_min)` [N m s/rad] |
    | 1   | ratchet command, leg 1 | the ratchet is commanded engaged while `a > 0` (the leg may compress, not extend) |
    | 2   | damping command, legs 2-3 | as 0, for legs 2 and 3 (they move together in this model)  |
    | 3   | ratchet command, legs 2-3 | as 1                                                        |

    The commanded damping adds to each leg's passive hinge damping (Table 2's 0.01 N m s/rad,
    0 with `damped=False`). `action_mode` as in `VRDLanderEnv`: `"damping+ratchet"` (default),
    `"damping"` (components 1 and 3 ignored, the ratchets free), `"ratchet"` (components 0 and 2
    ignored, the dampers at `c_min`). Actions outside the space are clipped to it (Gymnasium's
    continuous-control convention); an action of another shape, of a non-real dtype, or not
    finite raises `ValueError` naming `action`.

    **Actuators as they are** (on by default here; `VRDLanderEnv` has the same options, off by
    default):

    * *The damper's lag*: the damping in force follows the command through a first-order lag
      of time constant `damper_time_constant` (10 ms by default; magnetorheological dampers
      respond in 5 to 30 ms: Spencer, Dyke, Sain and Carlson 1997, J. Eng. Mech. 123(3), model
      the damper's response by a first-order filter of 190 1/s; Koo, Goncalves and Ahmadian
      2006, Smart Mater. Struct. 15, measure 10-30 ms). The lag's state is advanced exactly over
      each control step (`x <- u + (x - u) exp(-ctrl_dt / tau)` for a command `u` held over
      the step) and the kernel holds, over the step, the lag's mean over it
      (`u + (x - u) (tau / ctrl_dt)(1 - exp(-ctrl_dt / tau))`): the damper's torque is linear
      in the damping, so this is the lag's exact impulse over the step. The damping starts at
      `c_min`. `damper_time_constant=0`: the command acts at once.
    * *The ratchet pawl's delay*: the pawl engages once the command has been held
      `ratchet_delay` (5 ms by default, the response class of a small push-pull solenoid,
      a few to 20 ms in manufacturers' data sheets), rounded up to whole control steps
      (`ceil(ratchet_delay / ctrl_dt)` steps of commanding before the step in which it
      engages); it lifts in the step the command drops (the pawl's spring). `ratchet_delay=0`:
      engaged in the step it is commanded.

    ## Observation Space

    A float32 `ndarray` of what the lander measures, each channel a quantity divided by a
    fixed scale and saturated at the bounds (`env.unwrapped.observation_layout` names them;
    `decode(obs)` gives the physical values):

    | Num | Observation                                                    | Scale     | Min | Max |
    |-----|----------------------------------------------------------------|-----------|-----|-----|
    | 0   | IMU accelerometer, body x (towards leg 1): specific force of the chassis CoM, mean over the last step | 100 m/s^2 | -10 | 10 |
    | 1   | IMU accelerometer, body y (the lander's up): +g at rest on level ground | 100 m/s^2 | -10 | 10 |
    | 2   | IMU gyro: pitch rate (> 0 lifts leg 1)                         | 5 rad/s   | -10 | 10  |
    | 3   | pitch to the horizontal                                        | 0.5 rad   | -10 | 10  |
    | 4   | altimeter: height of the hinge plane's centre above the ground, vertically | 0.25 m | -10 | 10 |
    | 5   | leg 1's deflection from its rest angle                         | full stroke angle | -10 | 10 |
    | 6   | legs 2-3's deflection                                          | full stroke angle | -10 | 10 |
    | 7   | leg 1's deflection rate                                        | 50 rad/s  | -10 | 10  |
    | 8   | legs 2-3's deflection rate                                     | 50 rad/s  | -10 | 10  |
    | 9   | foot 1 presses the ground                                      | 0 or 1    | 0   | 1   |
    | 10  | feet 2-3 press the ground                                      | 0 or 1    | 0   | 1   |
    | 11  | leg 1's ratchet pawl engaged during the last step              | 0 or 1    | 0   | 1   |
    | 12  | legs 2-3's ratchet pawls engaged during the last step          | 0 or 1    | 0   | 1   |
    | 13  | leg 1's commanded damping in force (after the lag), mean over the last step | `c_max` | 0 | 10 |
    | 14  | legs 2-3's commanded damping in force                          | `c_max`   | 0   | 10  |
    | 15  | time since the first foot contact                              | 1 s       | 0   | 10  |

    At the reset (the first contact, the end of a free fall) the accelerometer reads 0. With
    `observe_params=True` seven privileged values follow: chassis mass (1 kg), gravity (9.81
    m/s^2), ground stiffness (4000 N/m), ground friction (1), vertical touchdown speed (5 m/s),
    each in [0, 10], and slope (30 deg) and horizontal touchdown velocity (1 m/s), in [-10, 10].

    **Sensor noise** is on by default: Gaussian, standard deviation `sensor_noise` = 0.01 in
    the normalised units on the nine continuous sensors 0-8 (1 m/s^2 on the accelerometer,
    0.05 rad/s on the gyro, 0.3 deg of pitch, 2.5 mm of altitude, 1 % of the stroke angle and
    0.5 rad/s on the legs' encoders: a MEMS IMU's class), drawn from the environment's
    `np_random` (seeded by `reset(seed=...)`), after which the values saturate at the bounds;
    a sequence of sixteen gives each channel its own; 0 turns it off.

    ## Rewards

    The return of an episode is exactly minus a weighted sum of its landing's metrics (those
    of `vrd_gym.physics.planar_metrics.PlanarMetrics`, taken along the ground's normal):

        return = -( w_peak    * peak_over_best
                  + w_rebound * rebound_height / available_stroke
                  + w_bottom  * bottomed_out
                  + w_slide   * |slide_distance| / leg_length
                  + w_fail    * failed )

    * `peak_over_best`: the chassis CoM's peak deceleration along the ground's normal over the
      episode, over the landing's best possible one `v_n^2 / (2 Y_available)` (Eq 30 with the
      full available stroke and this landing's normal touchdown speed `v_n`): it depends on the
      touchdown only, so a policy that uses less stroke does not look better.
    * `rebound_height / available_stroke`: the CoM's highest rise along the normal above its
      lowest point after the inversion point, in strokes.
    * `bottomed_out`: 1 if any leg passed its full stroke.
    * `|slide_distance| / leg_length`: how far the lander's centre of mass ended from where it
      touched down, along the slope, in leg lengths (either way).
    * `failed`: 1 if the lander tipped over (its centre of mass passed the downhill support
      and kept going, docs/planar_model.md §7), a chassis corner reached the ground (crash),
      or it departed (see Episode End). With `w_fail = 100` it outweighs the rest of any
      landing that did not fail.

    Weights are arguments (defaults 1, 1, 1, 1, 100). Each step's reward is minus the weighted
    increment of these running quantities over the step, so the rewards add up to the return
    (to float rounding) and arrive when earned. The last step's `info` carries every metric.

    ## Starting State

    The first foot contact of the ballistic fall (found exactly, `planar_model.touchdown`):
    legs at rest, the chassis with the domain's touchdown velocity (vertical
    `touchdown_speed_m_s`, horizontal `touchdown_horizontal_velocity_m_s`), pitch and pitch
    rate. The parameters are drawn at every reset from the domain with `np_random`; a domain
    names fields of `LanderParams` (the leg, the ground, gravity, the vertical touchdown) and
    of `PlanarLanderParams` (slope, touchdown attitude, soil):

    * `"nominal"`: Table 2 (vertical, level, flat; nothing drawn).
    * `"flat"`: vertical and level on flat ground, the first environment's task: Table 5's
      ranges of chassis mass, gravity, ground stiffness and friction.
    * `"slopes"`: slope uniform in [-10, 10] deg (`SLOPE_DESIGN_LIMIT_DEG`; > 0 puts leg 1
      downhill, the 1-2 landing mode; < 0 legs 2-3, the 2-1 mode), horizontal velocity in
      [-0.5, 0.5] m/s, pitch in [-10, 10] deg, pitch rate in [-30, 30] deg/s, foot friction in
      [0.2, 0.35] (`SKID_FRICTION`: enough to stand on the design slope, below the friction
      that locks the uphill leg, docs/planar_env.md "The friction window"), Earth's gravity
      and Table 2's drop.
    * `"lunar"`: `slopes` with the Moon's gravity (1.62 m/s^2) and a dissipative regolith (the
      `plastic` soil, restitution in [0.2, 0.5]).
    * `"small-body"`: a comet or an asteroid: gravity in [1e-4, 1e-2] m/s^2, touchdown speed in
      [0.1, 1] m/s (Philae's was 1 m/s), slope in [-10, 10] deg, horizontal drift in [-0.1, 0.1]
      m/s, pitch in [-10, 10] deg and no pitch rate (the fall from release lasts minutes), the
      plastic soil with restitution in [0.3, 0.9], foot friction in [0.2, 0.35]. The danger
      is bouncing away.
    * a mapping of field names (flat: leg and planar fields mixed) to a value, a `(low, high)`
      range or `{"choices": [...]}`, e.g. `{"slope_deg": (-20, 20), "gravity_m_s2": "mars"}`.

    `spring`, `damped`, `drop_height`, `touchdown_velocity` apply on top of the domain;
    `reset(options=...)` takes a mapping of the same form for one episode, and `"params"`, a
    complete `PlanarLanderParams`. The episode's parameters are `env.unwrapped.params`.

    ## Episode End

    1. Termination, settled: the lander has stayed at rest (its CoM slower than the settle
       speed, 1 cm/s, and its pitch rate below 1 deg/s) for 0.1 s (the kernel's criterion, the
       metrics' `settled`).
    2. Termination, failed: tipped over, crashed (a chassis corner on the ground), or
       departed: after the inversion point, with every foot off the ground and the CoM moving
       away from it, its ballistic flight would take it more than `departure_height` (1 m)
       above its touchdown height (`n_c + v_n^2 / (2 g cos(slope)) - n_c0`): in low gravity the
       lander has left for a flight no control can shorten (Philae's first bounce lasted two
       hours).
    3. Truncation: `max_episode_steps` control steps (1500, 1.5 s; the registered time limit).

    The `info` of the last step holds every field of `PlanarMetrics` under its name (floats,
    bools for its flags; a metric undefined in the episode, NaN there, is `inf`: the times of
    events that never came, `theoretical_best` without a deceleration space, ...), and
    `rebound_over_stroke`, `slide_over_leg_length`, `departed`, `failed`, `is_success` (not
    failed, not bottomed out) and `episode_return` (minus the weighted metrics); other steps
    return an empty `info`. No value of it is NaN.

    ## Arguments

    ```python
    >>> import gymnasium as gym
    >>> import vrd_gym
    >>> env = gym.make("vrd_gym/VRDPlanarLander-v0", domain="slopes")
    >>> obs, info = env.reset(seed=1)
    >>> obs.shape, env.action_space.shape
    ((16,), (4,))

    ```

    | Parameter              | Type                     | Default             | Description |
    |------------------------|--------------------------|---------------------|-------------|
    | `render_mode`          | str or None              | `None`              | `"rgb_array"`, `"human"` |
    | `config`               | PlanarEnvConfig or None  | `None`              | every setting below as one object (then leave the keywords at their defaults) |
    | `action_mode`          | str                      | `"damping+ratchet"` | also `"damping"`, `"ratchet"` |
    | `spring`               | str or None              | `None` (`"vrd"`)    | one of `vrd_gym.SPRING_MODELS`, every leg |
    | `damped`               | bool or None             | `None` (True)       | Table 2's passive hinge damping |
    | `domain`               | str or mapping           | `"nominal"`         | see Starting State |
    | `drop_height`          | float, (low, high), None | `None` (0.5 m)      | [m], above 0 |
    | `touchdown_velocity`   | float, (low, high), None | `None`              | vertical touchdown speed [m/s], instead of `drop_height` |
    | `params`               | PlanarLanderParams, None | `None`              | the parameters the domain starts from |
    | `c_min`, `c_max`       | float                    | 0.0, 0.2            | commanded damping range [N m s/rad], `0 <= c_min < c_max <= 10` |
    | `ctrl_dt`              | float                    | 1e-3                | control interval [s], (0, 1] |
    | `sim_dt`               | float                    | 2e-5                | physics step [s], (0, 0.01]; `ctrl_dt` a whole multiple of it |
    | `damper_time_constant` | float                    | 0.01                | the damper's lag [s], [0, 1] |
    | `ratchet_delay`        | float                    | 0.005               | the pawl's engagement delay [s], [0, 1] |
    | `w_peak`, `w_rebound`, `w_bottom`, `w_slide`, `w_fail` | float | 1, 1, 1, 1, 100 | reward weights, [0, 1e6] |
    | `observe_params`       | bool                     | `False`             | append the privileged parameters |
    | `sensor_noise`         | float or 16 floats       | 0.01                | noise standard deviation (normalised units), [0, 10] |
    | `departure_height`     | float                    | 1.0                 | [m], (0, 1e6], see Episode End |
    | `max_episode_steps`    | int or None              | 1500                | the environment's own step limit |

    Invalid arguments raise one line of `ValueError` naming the argument, its value and its
    valid range (`reset(options=...)` likewise). The settings as one object:
    `VRDPlanarLanderEnv(config=PlanarEnvConfig(domain="lunar"))`.

    ## Vectorized environment

    `VRDPlanarLanderVectorEnv` (the registered `vector_entry_point`) steps N landers in one
    compiled kernel call, each with its own generator and domain draws; it is bitwise
    identical to N of these environments seeded `seed, seed + 1, ...` in every autoreset mode
    (`NEXT_STEP`, `SAME_STEP`, `DISABLED`). `vrd_gym.sb3.make_planar_vec_env` gives a
    stable-baselines3 `VecEnv` on it.

    ```python
    >>> envs = gym.make_vec("vrd_gym/VRDPlanarLander-v0", num_envs=3)
    >>> envs
    VRDPlanarLanderVectorEnv(vrd_gym/VRDPlanarLander-v0, num_envs=3)

    ```

    ## Version History

    * v0: Initial version.
    """  # noqa: E501 (the Markdown tables of the Gymnasium docstring sections: a row cannot wrap)

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 50}
    _env_id = "vrd_gym/VRDPlanarLander-v0"

    def __init__(
        self,
        render_mode: str | None = None,
        *,
        config: PlanarEnvConfig | None = None,
        action_mode: str = "damping+ratchet",
        spring: str | None = None,
        damped: bool | None = None,
        domain: DomainSpec = "nominal",
        drop_height: float | tuple[float, float] | None = None,
        touchdown_velocity: float | tuple[float, float] | None = None,
        params: PlanarLanderParams | None = None,
        c_min: float = DEFAULT_C_MIN,
        c_max: float = DEFAULT_C_MAX,
        ctrl_dt: float = DEFAULT_CTRL_DT,
        sim_dt: float = DEFAULT_PLANAR_SIM_DT,
        damper_time_constant: float = DEFAULT_DAMPER_TIME_CONSTANT_S,
        ratchet_delay: float = DEFAULT_RATCHET_DELAY_S,
        w_peak: float = DEFAULT_PLANAR_WEIGHTS["w_peak"],
        w_rebound: float = DEFAULT_PLANAR_WEIGHTS["w_rebound"],
        w_bottom: float = DEFAULT_PLANAR_WEIGHTS["w_bottom"],
        w_slide: float = DEFAULT_PLANAR_WEIGHTS["w_slide"],
        w_fail: float = DEFAULT_PLANAR_WEIGHTS["w_fail"],
        observe_params: bool = False,
        sensor_noise: float | Sequence[float] = DEFAULT_PLANAR_SENSOR_NOISE,
        departure_height: float = DEFAULT_DEPARTURE_HEIGHT_M,
        max_episode_steps: int | None = DEFAULT_PLANAR_MAX_EPISODE_STEPS,
    ):
        self._set_render_mode(render_mode)
        self.config = PlanarEnvConfig.resolve(
            config, action_mode=action_mode, spring=spring, damped=damped, domain=domain,
            drop_height=drop_height, touchdown_velocity=touchdown_velocity, params=params,
            c_min=c_min, c_max=c_max, ctrl_dt=ctrl_dt, sim_dt=sim_dt,
            damper_time_constant=damper_time_constant, ratchet_delay=ratchet_delay,
            w_peak=w_peak, w_rebound=w_rebound, w_bottom=w_bottom, w_slide=w_slide,
            w_fail=w_fail, observe_params=observe_params, sensor_noise=sensor_noise,
            departure_height=departure_height, max_episode_steps=max_episode_steps,
        )
        cfg = self.config
        self.action_space = cfg.action_space()
        self.observation_space = cfg.observation_space()
        self._core = PlanarCore(1, cfg)
        self.params: PlanarLanderParams = cfg.domain.fixed_params
        self._obs = np.empty((1, cfg.obs_dim), np.float32)
        self._rew = np.zeros(1)
        self._term = np.zeros(1, dtype=np.bool_)
        self._trunc = np.zeros(1, dtype=np.bool_)
        self._done = False
        self._warned_done = False
        self._renderer: PlanarRenderer | None = None

    # --------------------------------------------------------------------------- API --
    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        cfg = self.config
        self.params = cfg.domain.sample(self.np_random, options)
        obs = np.empty(cfg.obs_dim, np.float32)
        self._core.reset_one(0, self.params, obs)
        cfg.add_noise(obs, self.np_random)
        self._done = False
        self._warned_done = False
        if self.render_mode == "human":
            self.render()
        return obs, {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, SupportsFloat, bool, bool, dict]:
        if type(action) is not np.ndarray or action.shape != (4,) or (
                action.dtype not in _FLOAT_ACTIONS) or not action.flags.c_contiguous:
            action = coerce_actions(action, (4,), "action")
        if not np.isfinite(action).all():
            raise ValueError(f"action = {action.tolist()!r} must be finite (the damping and the "
                             "ratchet commands, each in [-1, 1])")
        obs = self._obs
        self._core.step(action.reshape(1, 4), _NO_SKIP, obs, self._rew, self._term, self._trunc)
        out = obs[0].copy()
        self.config.add_noise(out, self.np_random)
        terminated = bool(self._term[0])
        truncated = bool(self._trunc[0])
        reward = float(self._rew[0])
        if self.render_mode == "human":
            self.render()
        if terminated or truncated or self._done:
            return out, reward, terminated, truncated, self._last_step_info()
        return out, reward, False, False, {}

    # ---------------------------------------------------------------------- extras --
    def episode_info(self) -> dict[str, Any]:
        """Every metric of the episode so far (what the last step's ``info`` holds)."""
        return self._core.episode_info(0)

    @property
    def state(self) -> np.ndarray:
        """The physical state, a copy: columns ``vrd_gym.physics.planar_kernel.STATE`` (x, y,
        pitch, the legs' deflections [m, rad], their rates, the soil's dents)."""
        return self._core.batch.state[0].copy()

    def _frame(self) -> np.ndarray:
        if self._renderer is None:
            self._renderer = PlanarRenderer()
        return frame_of(self._renderer, self._core, 0)

