# The weakest architectural guess (issue 14): the thesis says TpTf's heads "iteratively
# expand patches", but the configs use one patch-expansion stage and a 4x bilinear upsampling.
# The second expansion carries no encoder block (`head_block_stages: 1`): with one, its global
# attention over the 4x finer token grid made an iteration an order of magnitude slower than
# the one-stage one on a 2-core CPU.
# Otherwise this is the grid's cpu-tptf-block-insertion-10 run (the CPU protocol:
# half width, 10 demonstrations, 2 000 iterations, a checkpoint every 250, the same 20 test
# seeds) with two expansion stages and a 2x upsampling. `make ablation-head-stages` runs it.
name: cpu-tptf-head-stages-2-block-insertion-10
task: block-insertion
scale: cpu
runs_dir: runs
workers: 2
data:
  root: data
  train_episodes: 10
  test_episodes: 20
model:
  name: tptf
  backbone: {dim: 288, head_stages: 2, head_block_stages: 1}
train:
  n_demos: 10
  iterations: 2000
  interval: 250
  learning_rate: 1.0e-4
  seed: 0
  augment: true
eval:
  episodes: 20
  last: 4
