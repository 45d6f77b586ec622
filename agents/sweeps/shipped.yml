# The runs behind the shipped agents (agents/pretrained/MANIFEST.md) as one sweep: PPO on the
# default task with three seeds at the shipped budget, SAC on it, and PPO on the linear spring.
# The best trial of each algorithm on each environment by the training-domain evaluation is
# the choice the manifest made by hand (ppo: seed 1 there).
#
#   vrd-gym sweep agents/sweeps/shipped.yml                  # the full budgets, a local Ray
#   vrd-gym sweep agents/sweeps/shipped.yml --address auto   # on a Ray cluster
#   vrd-gym sweep agents/sweeps/shipped.yml --timesteps 2048 --eval-episodes 4 \
#       --evaluations 2 --group-episodes 4                   # a tiny budget (the test's)
name: shipped

# The selection: the last periodic evaluation (100 seeded landings of the training domain,
# the deterministic policy), as the manifest's first column; the higher the better.
# benchmark/table5/return_mean would select by the benchmark group instead.
metric: eval/return_mean
mode: max

# Named environments: arguments on top of the hyperparameter file's env_kwargs (the default
# task: the VRD spring, the Table 5 ranges, drops of 0.1-1 m).
envs:
  vrd: {}
  linear: {spring: linear}

evaluation:
  episodes: 100          # landings of each periodic evaluation (seeds from 900000)
  evaluations: 20        # periodic evaluations (and checkpoints) per trial
  groups: [table5, nominal]   # the benchmark groups of the final evaluation
  group_episodes: 200    # landings of a randomised group (table5: seeds 1000-1199)

# Each grid is the product of its lists; the sweep is the union of the grids. hyperparams:
# an rl-zoo3 file (default agents/hyperparams/ALGO.yml); overrides: its keys replaced, by a
# value, {grid_search: [...]}, or a draw ({uniform|loguniform: [low, high]}, {choice: [...]},
# {randint: [low, high]}; num_samples draws per grid point, seeded by search_seed).
grids:
  - algo: ppo
    seed: [0, 1, 2]
    env: vrd
    timesteps: 2000000
  - algo: sac
    seed: 0
    env: vrd
    timesteps: 600000
  - algo: ppo
    seed: 0
    env: linear
    timesteps: 4000000

resources:
  cpus_per_trial: 1
