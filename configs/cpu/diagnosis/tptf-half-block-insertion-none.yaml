# Diagnosis of the TpTf family's lag (issue "the TpTf family learns"): the "before" curve of
# TpTf at the CPU protocol's half width (configs/cpu/protocol/block-insertion-tptf.yaml),
# identical to it but for the raw, unscaled place logits (transport.logit_scale: none) and a
# run of 750 iterations: the first three checkpoints of both runs compare the scale alone.
# Pick and place errors come from `tptf probe --validation 5` on train-split episodes 10-14,
# outside the demonstration pool.
name: diagnosis-tptf-half-block-insertion-none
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
  backbone: {dim: 288}    # half of the paper size
  transport: {logit_scale: none}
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
