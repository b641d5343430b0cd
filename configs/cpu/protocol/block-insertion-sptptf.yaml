# The CPU protocol (issue "the TpTf family learns"): what the cpu-scale grid trains each model
# with. Every model at half its paper width; block-insertion, 10 demonstrations, SE(2)
# augmentation, Adam lr 1e-4, batch 1, seed 0; 2 000 iterations with a checkpoint every 250,
# each scored on the same 20 test episodes; L4 = the last four checkpoints.
name: cpu-sptptf-block-insertion-10
task: block-insertion
scale: cpu
runs_dir: runs
workers: 2
data:
  root: data
  train_episodes: 10
  test_episodes: 20
model:
  name: sptptf
  # half of the paper size's width 384; two head stages, the second without a block
  # (the head-stage ablation's decision, paper/cpu-scale.md)
  backbone: {dim: 192, head_stages: 2, head_block_stages: 1}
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
