# Residual PPO (a bounded correction of the constant-force law's damping command,
# agents/hyperparams/ppo-residual.yml) over three seeds, for the comparison with the plain PPO
# and the distilled student of agents/pretrained/MANIFEST.md.
#
#   vrd-gym sweep agents/sweeps/residual.yml --out runs/sweep-residual
#
# The pick among the seeds: the last periodic evaluation (100 seeded landings of the training
# domain, seeds from 900000), fixed before the benchmark is run.
name: residual

metric: eval/return_mean
mode: max

envs:
  vrd: {}

evaluation:
  episodes: 100
  evaluations: 10
  groups: [table5, nominal]
  group_episodes: 200

grids:
  - algo: ppo
    seed: [0, 1, 2]
    env: vrd
    timesteps: 400000
    hyperparams: agents/hyperparams/ppo-residual.yml

resources:
  cpus_per_trial: 1
