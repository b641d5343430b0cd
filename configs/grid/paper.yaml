# The paper scale: the thesis's protocol (§4.1), for GPU clusters. 40 000 iterations per run, a
# checkpoint every 1 000, L4 = the last four (the final 10%), 100 test episodes per checkpoint
# and task, 1/10/100/1000 demonstrations, paper-size models.
# Where the thesis leaves a value open, the original Transporter's choice is used: Adam at
# lr 1e-4, batch 1, SE(2) augmentation; the demonstrations of a run are drawn with the run seed
# from the first 1 000 successful train-split episodes (even seeds); the test scenes are the
# first 100 odd seeds the oracle solves; one seed (0) per run.
scale: paper
description: |
  paper: the thesis's protocol, 40 000 iterations, checkpoint every 1 000, 100 test episodes;
  step times from results/bench/gpu/ where a GPU was measured, else a 2-core CPU's (criterion)
iterations: 40000
interval: 1000
eval_episodes: 100
last: 4
train_episodes: 1000
learning_rate: 1.0e-4
seed: 0
workers: 2
cost:
  # GPU step times, where `make gpu-check` has run on a CUDA machine; until then the CPU's.
  step_iterations: results/bench/gpu/iterations.json
  step_bench: results/bench/2026-12-13-intel-xeon-2c/summary.json
  bench_names:
    transporter: transporter_iteration/fast
    tptf: tptf_iteration/tptf
    tptf-xs: tptf_iteration/tptf-xs
    sptptf: sptptf_iteration/sptptf
  episode_runs: results/quickstart-transporter
