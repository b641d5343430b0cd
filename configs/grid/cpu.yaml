# The CPU scale (a 2-core machine): the protocol of configs/cpu/protocol/ (issue "the TpTf
# family learns") on four tasks of different kinds, 10 demonstrations, κ = 1 and 100. Every
# model at half its paper width; 2 000 iterations with a checkpoint every 250 (L4 = the last
# four), 20 test episodes per checkpoint and task, the same seeds for every model.
scale: cpu
description: |
  cpu: 4 tasks (block-insertion, place-red-in-green, towers-of-hanoi, align-box-corner),
  10 demos, kappa 1 and 100, half-width models, 2 000 iterations, checkpoint every 250,
  20 test episodes per checkpoint and task
tasks: [block-insertion, place-red-in-green, towers-of-hanoi, align-box-corner]
demos: [10]
kappa: [1, 100]
extra_models: [tptf-xs]     # the thesis has it only in Table 4.4; here in every table
models:
  transporter: {base_width: 32}
  # The TpTf family's heads at this scale: two patch-expansion stages, the second without an
  # encoder block, and a 2x upsampling. The head-stage ablation decided it for TpTf
  # (paper/cpu-scale.md, "two head stages against one"); TpTf-xs and SpTpTf share the heads.
  # Its other variant, one stage as configs/models/ has it, is configs/cpu/ablation/head-stages/.
  # configs/models/ keeps one stage for the paper size, whose counts match Table 4.3 with it.
  tptf: {backbone: {dim: 288, head_stages: 2, head_block_stages: 1}}
  tptf-xs: {backbone: {dim: 192, head_stages: 2, head_block_stages: 1}}
  sptptf: {backbone: {dim: 192, head_stages: 2, head_block_stages: 1}}
iterations: 2000
interval: 250
eval_episodes: 20
last: 4
train_episodes: 10
learning_rate: 1.0e-4
seed: 0
workers: 2
cost:
  # `make bench BENCH_SCALE=cpu` on a quiet 2-core machine: the fp32 batch-1 step of every
  # model as this scale builds it (two head stages for the TpTf family), on two torch threads
  # (how `make reproduce SCALE=cpu` runs). amd-epyc-2c/iterations-cpu.json is older: one stage.
  step_iterations: results/bench/amd-epyc-bf16-2c/iterations-cpu.json
  step_runs: "results/grid/cpu/cpu-{model}-block-insertion-10"
  # Evaluation episodes per task: each model's run of the task, else the other models' mean,
  # else the oracle's (a lower bound) until some model has run the task.
  episode_runs: "results/grid/cpu/cpu-{model}-{task}-10"
  episode_oracle: "results/ravens/oracle/{task}.json"
