# `make throughput`'s second policy: a Transporter at the cpu scale (half width) on
# block-insertion, trained only far enough to write two checkpoints (the throughput script
# times the second, whose simulator workers the first started). Evaluation throughput is
# timed with the heaviest of the four policies as well as the quickstart's cheapest one, so
# that the share of the policy's forward passes in an episode is seen at both ends; what the
# checkpoint scores does not matter for the rate, only that 1 and 2 workers score the same.
name: throughput-transporter-block-insertion
task: block-insertion
scale: cpu
runs_dir: runs
workers: 2
data:
  root: data
  train_episodes: 10
  test_episodes: 20
model:
  name: transporter       # configs/models/transporter.yaml at half width, as the cpu grid
  base_width: 32
train:
  n_demos: 10
  iterations: 40
  interval: 20
  learning_rate: 1.0e-4
  seed: 0
  augment: true
eval:
  episodes: 1
  last: 2
