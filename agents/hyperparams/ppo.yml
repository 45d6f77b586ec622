# PPO on the VRD lander, in rl-zoo3's hyperparameter format (one entry per environment id).
#   python -m agents.train --algo ppo
#   python -m rl_zoo3.train --algo ppo --env vrd_gym/VRDLander-v0 --gym-packages vrd_gym \
#       --conf-file agents/hyperparams/ppo.yml
# The default task: the VRD spring, damping and ratchet commanded, the Table 5 ranges of mass,
# gravity, ground stiffness and friction, and drop heights from 0.1 m to 1 m.
vrd_gym/VRDLander-v0:
  n_envs: 16
  # Decisions of the agent; with the frame skip below each is 4 control steps (4 ms).
  n_timesteps: !!float 2e6
  policy: 'MlpPolicy'
  # Observations normalised by running statistics (saved with the model); the return is the
  # landing's metrics, already of order one, so rewards are left as they are.
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  env_kwargs:
    domain: table5
    drop_height: [0.1, 1.0]
  # The agent acts every 4 ms (a stroke lasts 50-150 ms): with a decision every 1 ms the
  # ratchet's and the damper's effects arrive too many steps later to be credited.
  env_wrapper:
    - rl_zoo3.wrappers.FrameSkip:
        skip: 4
  # The last 4 decisions' observations side by side (16 ms of history: gravity, the landing's
  # energy and the damper's effect are visible in their differences).
  frame_stack: 4
  n_steps: 128
  batch_size: 512
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: lin_3e-4
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-1.0)"
