# dagger-mass on Table 4's linear spring (python -m agents.distil --config THIS): a correction
# of the chassis mass that constant-force-linear (the constant-force law with the linear
# spring's torque, Eq 25, in place of the drum's force) assumes, learned by DAgger from that
# law told each landing's own mass, in
# rl-zoo3's hyperparameter format (the student is the actor of a PPO model of this shape; PPO's
# own settings are unused by the distillation but let python -m agents.train fine-tune it).
#   python -m agents.distil --config agents/hyperparams/dagger-mass-linear.yml --seed 0
# The task is ppo-linear's: the linear spring, damping and ratchet commanded, the Table 5
# ranges of mass, gravity, ground stiffness and friction, drop heights from 0.1 m to 1 m.
vrd_gym/VRDLander-v0:
  n_envs: 64
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  env_kwargs:
    domain: table5
    drop_height: [0.1, 1.0]
    spring: linear
  # The correction is the logarithm of the factor on the law's mass, at most 0.75 either way
  # (a factor of 0.47 to 2.1: the Table 5 range around the design's 0.9 kg). The law acts at
  # every control step (inside the frame skip), the correction is held for 4.
  env_wrapper:
    - vrd_gym.policies.residual.ResidualWrapper:
        base: constant-force-linear
        mode: parameter
        scale: [0.75]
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
  policy_kwargs: "dict(net_arch=dict(pi=[256, 256], vf=[64, 64]), log_std_init=-1.0)"
