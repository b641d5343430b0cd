name: cpu-quarter-transporter-block-insertion-10
task: block-insertion
scale: cpu
runs_dir: /work/grid/runs/cpu-quarter
workers: 2
data:
  root: /work/grid/data
  train_episodes: 10
  test_episodes: 20
  raw_images: false
model:
  kind: transporter
  base_width: 16
  feature_channels: 3
  transport:
    crop_size: 64
    n_rotations: 36
    interp: nearest
    crop_strategy: window
    correlation: fft
    logit_scale: none
train:
  n_demos: 10
  iterations: 2000
  interval: 250
  learning_rate: 0.0001
  seed: 0
  augment: true
eval:
  episodes: 20
  last: 4
