name: cpu-quarter-tptf-xs-block-insertion-10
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
  kind: tptf-xs
  backbone:
    height: 320
    width: 160
    patch_size: 8
    dim: 96
    depth: 4
    mlp_ratio: 5
    head_stages: 2
    head_blocks: 1
    head_block_stages: 1
    head_mlp_ratio: 2
    feature_channels: 3
  attention:
    head_dim: 24
  transport:
    crop_size: 64
    n_rotations: 36
    interp: nearest
    crop_strategy: window
    correlation: fft
    logit_scale: inv-sqrt-d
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
