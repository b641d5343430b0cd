# Smoke test of multi-task training (CI): two tasks, 1 demonstration each, S(Φ, κ = 2) for
# 4 iterations of a tiny Transporter, each checkpoint scored on 1 test episode per task. Checks
# that demos -> train -> per-task eval runs and writes well-formed files; its scores mean nothing.
name: smoke-multi-task
multi_task:
  tasks: [block-insertion, place-red-in-green]
  kappa: 2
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
