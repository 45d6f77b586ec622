# PPO learning a bounded correction to the constant-force law (residual policy learning), in
# rl-zoo3's hyperparameter format (one entry per environment id).
#   python -m agents.train --algo ppo --config agents/hyperparams/ppo-residual.yml
#   python -m rl_zoo3.train --algo ppo --env vrd_gym/VRDLander-v0 --gym-packages vrd_gym \
#       --conf-file agents/hyperparams/ppo-residual.yml
# The task is ppo.yml's: the VRD spring, damping and ratchet commanded, the Table 5 ranges of
# mass, gravity, ground stiffness and friction, drop heights from 0.1 m to 1 m.
vrd_gym/VRDLander-v0:
  n_envs: 64
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  # Rewards normalised too: the returns of the domain's landings span -1 to -40, most of it
  # out of the correction's reach.
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  env_kwargs:
    domain: table5
    drop_height: [0.1, 1.0]
  # The agent's action is a correction of the law's: the damping command moves by at most 1
  # (half the damping range), the law's ratchet is left as it is. The law acts at every
  # control step (inside the frame skip), the correction is held for 4.
  env_wrapper:
    - vrd_gym.policies.residual.ResidualWrapper:
        base: vrd_gym.policies.heuristics:ConstantForce
        scale: [1.0, 0.0]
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
