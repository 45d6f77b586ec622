# SAC on the VRD lander, in rl-zoo3's hyperparameter format (one entry per environment id).
#   python -m agents.train --algo sac
#   python -m rl_zoo3.train --algo sac --env vrd_gym/VRDLander-v0 --gym-packages vrd_gym \
#       --conf-file agents/hyperparams/sac.yml
# The default task: the VRD spring, damping and ratchet commanded, the Table 5 ranges of mass,
# gravity, ground stiffness and friction, and drop heights from 0.1 m to 1 m.
vrd_gym/VRDLander-v0:
  n_envs: 8
  # Decisions of the agent; with the frame skip below each is 4 control steps (4 ms).
  n_timesteps: !!float 6e5
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  env_kwargs:
    domain: table5
    drop_height: [0.1, 1.0]
  env_wrapper:
    - rl_zoo3.wrappers.FrameSkip:
        skip: 4
  learning_rate: !!float 3e-4
  buffer_size: 1000000
  learning_starts: 10000
  batch_size: 256
  tau: 0.005
  gamma: 0.99
  # One gradient step per decision of the 8 landers (8 transitions).
  train_freq: 1
  gradient_steps: 1
  ent_coef: 'auto'
  policy_kwargs: "dict(net_arch=[256, 256])"
