# Smoke test of the whole pipeline (CI): 1 demonstration, 4 iterations of a tiny Transporter,
# 1 test episode. Checks that demos -> train -> eval runs and writes well-formed files; its
# score means nothing.
name: smoke-block-insertion
task: block-insertion
scale: smoke
runs_dir: runs
workers: 1
data:
  root: data
  train_episodes: 1
  test_episodes: 1
model:
  name: transporter       # configs/models/transporter.yaml, shrunk:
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
