# The cpu scale at a quarter of the paper's widths (the cpu grid's halved): the issue "every
# scored task learned" lets the cpu scale shrink its width before dropping tasks or seeds when
# the longer schedules do not fit the budget, and asks for one paired run showing that the
# smaller width changes no ordering on block-insertion. This grid is that run (`tptf grid run
# --scale cpu-quarter --only '*-block-insertion-*'`) and the step times of the quarter width
# (`make bench BENCH_SCALE=cpu-quarter`); otherwise the cpu grid's protocol, 2 000 iterations.
# Evaluation episodes are priced from the half-width runs until this grid has its own.
scale: cpu
# The pairing rule 1 of results/curves/README.md applies: the order of the models' L4 means on
# block-insertion against the cpu grid's (paper/cpu-quarter-pairing.md).
pairs_with: {grid: cpu, tasks: [block-insertion]}
description: |
  cpu-quarter: the cpu grid (4 tasks, 10 demos, kappa 1 and 100, 2 000 iterations, checkpoint
  every 250, 20 test episodes) at quarter width: Transporter 16, TpTf 144, TpTf-xs and SpTpTf 96
tasks: [block-insertion, place-red-in-green, towers-of-hanoi, align-box-corner]
demos: [10]
kappa: [1, 100]
extra_models: [tptf-xs]     # the thesis has it only in Table 4.4; here in every table
models:
  transporter: {base_width: 16}
  # The TpTf family's heads at this scale: two patch-expansion stages, the second without an
  # encoder block, and a 2x upsampling. The head-stage ablation decided it for TpTf
  # (paper/cpu-scale.md, "two head stages against one"); TpTf-xs and SpTpTf share the heads.
  # Its other variant, one stage as configs/models/ has it, is configs/cpu/ablation/head-stages/.
  # configs/models/ keeps one stage for the paper size, whose counts match Table 4.3 with it.
  # Half the cpu grid's widths with the cpu grid's head counts (6 and 4 in the encoder), so
  # heads of 24 rather than 48: the head-stage width (half the encoder's) must divide by them.
  tptf: {backbone: {dim: 144, head_stages: 2, head_block_stages: 1}, attention: {head_dim: 24}}
  tptf-xs: {backbone: {dim: 96, head_stages: 2, head_block_stages: 1}, attention: {head_dim: 24}}
  sptptf: {backbone: {dim: 96, head_stages: 2, head_block_stages: 1}}
iterations: 2000
interval: 250
eval_episodes: 20
last: 4
train_episodes: 10
learning_rate: 1.0e-4
seed: 0
workers: 2
cost:
  # `tptf bench --scale cpu-quarter --precision fp32 --batch 1` on a quiet 2-core machine:
  # the fp32 batch-1 step of every model at this width, on two torch threads.
  step_iterations: results/bench/amd-epyc-bf16-2c/iterations-cpu-quarter.json
  step_runs: "results/grid/cpu-quarter/cpu-quarter-{model}-block-insertion-10"
  # Evaluation episodes per task: each model's run of the task, else the other models' mean,
  # else the oracle's (a lower bound) until some model has run the task.
  episode_runs: "results/grid/cpu/cpu-{model}-{task}-10"
  episode_oracle: "results/ravens/oracle/{task}.json"
