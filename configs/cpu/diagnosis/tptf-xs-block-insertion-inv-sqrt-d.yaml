# Diagnosis of the TpTf family's lag (issue "the TpTf family learns"): TpTf-xs at the paper size
# under the quickstart's protocol (block-insertion, 10 demonstrations, SE(2) augmentation,
# Adam lr 1e-4, batch 1, seed 0), a checkpoint every 250 iterations scored on the 20 test
# episodes, with the place logits divided by sqrt(C c^2) (transport.logit_scale).
# Pick and place errors come from `tptf probe --validation 5` on train-split episodes 10-14,
# outside the demonstration pool.
name: diagnosis-tptf-xs-block-insertion-inv-sqrt-d
task: block-insertion
scale: cpu
runs_dir: runs
workers: 2
data:
  root: data
  train_episodes: 10
  test_episodes: 20
model:
  name: tptf-xs
  transport: {logit_scale: inv-sqrt-d}
train:
  n_demos: 10
  iterations: 750
  interval: 250
  learning_rate: 1.0e-4
  seed: 0
  augment: true
eval:
  episodes: 20
  last: 4
