# The DAgger students behind the shipped `dagger-mass` and `dagger-mass-linear`
# (agents/pretrained/MANIFEST.md) as one sweep: three seeds of each, with the manifest's
# settings. The best trial of each environment by the training-domain evaluation is the pick
# the manifest made (seed 0 for both).
#
#   vrd-gym sweep agents/sweeps/dagger.yml --out runs/sweep-dagger
#   vrd-gym sweep agents/sweeps/dagger.yml --timesteps 2048 --eval-episodes 4 \
#       --group-episodes 4                               # a tiny budget (the test's)
#
# A DAgger trial (algo: dagger) runs agents.distil.distil on the configuration file given as
# hyperparams; its overrides may set DAgger's own settings (iterations, decisions, epochs,
# batch_size, learning_rate, teacher_delay, deadband_quantile) beside rl-zoo3 hyperparameters.
# A budget (timesteps) sets the decisions per iteration to fit it.
name: dagger

metric: eval/return_mean
mode: max

envs:
  vrd: {}
  linear: {spring: linear}

evaluation:
  episodes: 100          # the periodic evaluation's landings (seeds from 900000)
  groups: [table5, nominal]
  group_episodes: 200

grids:
  - algo: dagger
    seed: [0, 1, 2]
    env: vrd
    hyperparams: agents/hyperparams/dagger-mass.yml
    overrides: {iterations: 10, epochs: 16, decisions: 256, teacher_delay: 4,
                deadband_quantile: 0.99}
  - algo: dagger
    seed: [0, 1, 2]
    env: linear
    hyperparams: agents/hyperparams/dagger-mass-linear.yml
    overrides: {iterations: 10, epochs: 16, decisions: 256, teacher_delay: 4,
                deadband_quantile: 1.0}

resources:
  cpus_per_trial: 1
