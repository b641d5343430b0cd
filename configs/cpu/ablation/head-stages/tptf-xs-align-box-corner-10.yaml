# The head-stage ablation (issue 14): the thesis says the heads "iteratively expand patches",
# and how many times is a guess. The CPU grid's TpTf family has two patch-expansion stages per
# head (the second without an encoder block), since this ablation decided so for TpTf
# (paper/cpu-scale.md, "two head stages against one"). This is the grid's
# cpu-tptf-xs-align-box-corner-10 run with the other variant: one stage and a 4x bilinear
# upsampling, as configs/models/tptf-xs.yaml has it (the CPU protocol otherwise: half width,
# 10 demonstrations, 2 000 iterations, a checkpoint every 250, the same 20 test seeds).
# `make ablation-head-stages` runs it.
name: cpu-tptf-xs-head-stages-1-align-box-corner-10
task: align-box-corner
scale: cpu
runs_dir: runs
workers: 2
data:
  root: data
  train_episodes: 10
  test_episodes: 20
model:
  name: tptf-xs
  backbone: {dim: 192}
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
