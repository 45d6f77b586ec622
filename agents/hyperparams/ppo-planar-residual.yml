# PPO learning a bounded correction to the planar-levelling law on the planar lander
# (residual policy learning), in rl-zoo3's hyperparameter format.
#   python -m agents.train --algo ppo --env-id vrd_gym/VRDPlanarLander-v0 \
#       --config agents/hyperparams/ppo-planar-residual.yml
# The training domain spans the benchmark's slopes and lunar landings without being either:
# the slopes' touchdowns (slope, horizontal velocity, pitch, pitch rate), gravity from the
# Moon's to the Earth's, either soil (the paper's or the plastic regolith), foot friction
# 0.15-0.4 (around the domains' skid friction, 0.2-0.35).
# Its evaluation seeds are agents.train's (from 900000), the benchmark's never.
vrd_gym/VRDPlanarLander-v0:
  n_envs: 64
  # Decisions of the agent; with the frame skip below each is 4 control steps (4 ms).
  n_timesteps: !!float 4e5
  policy: 'MlpPolicy'
  # Returns span about -1 to -100 (the failure term dominates): rewards normalised too.
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  env_kwargs:
    domain:
      slope_deg: [-10.0, 10.0]
      touchdown_horizontal_velocity_m_s: [-0.5, 0.5]
      touchdown_pitch_deg: [-10.0, 10.0]
      touchdown_pitch_rate_deg_s: [-30.0, 30.0]
      gravity_m_s2: [1.62, 9.81]
      soil_model: {choices: [paper, plastic]}
      ground_friction: [0.15, 0.4]
  # The correction moves each leg group's damping command by at most 1 (half the range) and
  # leaves the law's ratchets as they are. The law acts at every control step (inside the
  # frame skip), the correction is held for 4.
  env_wrapper:
    - vrd_gym.policies.residual.ResidualWrapper:
        base: vrd_gym.policies.planar:PlanarLevelling
        base_kwargs: {stroke_fraction: 0.6, k_rate: 0.05, lock_on_turn: true}
        scale: [1.0, 0.0, 1.0, 0.0]
    - rl_zoo3.wrappers.FrameSkip:
        skip: 4
  frame_stack: 4
  n_steps: 64
  batch_size: 1024
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: lin_3e-4
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-1.0)"
