# The GPU check's training run at smoke size (bundle/gpu-check.sh --size smoke): a tiny Transporter
# on one block-insertion demonstration for 4 iterations, so that the bundle's whole path runs
# on a CPU in a test. Its numbers mean nothing.
name: gpu-check-transporter-block-insertion-1
task: block-insertion
scale: smoke
runs_dir: runs
workers: 1
data:
  root: data
  train_episodes: 1
  test_episodes: 1
model:
  name: transporter       # configs/models/transporter.yaml, shrunk as configs/grid/smoke.yaml:
  base_width: 8
  transport: {crop_size: 16, n_rotations: 4}
train:
  n_demos: 1
  iterations: 4
  interval: 2
  learning_rate: 1.0e-4
  seed: 0
  augment: true
eval:
  episodes: 1
  last: 2
