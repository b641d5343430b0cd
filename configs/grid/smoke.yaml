# The smoke scale (CI, minutes): every table's machinery on two tasks, 1 demonstration, κ = 1,
# tiny models, 4 iterations with a checkpoint every 2, 1 test episode per checkpoint and task.
# Its numbers mean nothing; they show that planning, running, collecting and rendering work.
scale: smoke
description: |
  smoke: 2 tasks, 1 demo, kappa 1, tiny models, 4 iterations, 1 test episode per checkpoint
tasks: [block-insertion, place-red-in-green]
demos: [1]
kappa: [1]
models:
  transporter: {base_width: 8, transport: {crop_size: 16, n_rotations: 4}}
  # TpTf-xs is 2/3 of TpTf's width at the same head width, as in the paper (576 and 384,
  # heads of 48), so the two are different networks here too.
  tptf:
    backbone: {dim: 48, depth: 1, mlp_ratio: 2}
    attention: {head_dim: 16}
    transport: {crop_size: 16, n_rotations: 4}
  tptf-xs:
    backbone: {dim: 32, depth: 1, mlp_ratio: 2}
    attention: {head_dim: 16}
    transport: {crop_size: 16, n_rotations: 4}
  sptptf:
    backbone: {dim: 32, depth: 1, mlp_ratio: 2}
    transport: {crop_size: 16, n_rotations: 4}
iterations: 4
interval: 2
eval_episodes: 1
last: 2
train_episodes: 1
learning_rate: 1.0e-4
seed: 0
workers: 1
