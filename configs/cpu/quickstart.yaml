# Quickstart (the README's main command, `make quickstart`): oracle demonstrations, training
# and evaluation of SpTpTf on block-insertion, sized to finish within 15 minutes on a 2-core
# CPU and still reach the 80% bar. The choices, all for time:
# - the model: SpTpTf, the cheapest step of the four (thesis Table 4.3, and the training wall
#   times in results/grid/cpu/*/run.json), at half its paper width (dim 192), exactly as the
#   CPU-scale grid trains it (configs/grid/cpu.yaml);
# - precision fp32: bf16 is faster only on CPUs with bf16 units (AVX512-BF16 or AMX) and is
#   emulated, slower than fp32, elsewhere (`make bench`, results/bench/);
# - 800 iterations with a checkpoint every 200, 20 test episodes each, L4 = all four: the CPU
#   protocol's SpTpTf run (results/grid/cpu/cpu-sptptf-block-insertion-10/) was above 80%
#   from its first checkpoint (250) on, so the quickstart stops at 800 of that run's 2 000;
# - everything else is the original's: 10 demonstrations, SE(2) augmentation, Adam at lr 1e-4,
#   batch 1, crop 64, 36 rotations, seed 0.
# The Transporter's quickstart (53 minutes) is configs/cpu/quickstart-transporter.yaml.
name: quickstart-sptptf-block-insertion
task: block-insertion
scale: cpu
runs_dir: runs
workers: 2
data:
  root: data
  train_episodes: 10
  test_episodes: 20
model:
  name: sptptf
  backbone: {dim: 192}    # half of the paper size's 384
train:
  n_demos: 10
  iterations: 800
  interval: 200
  learning_rate: 1.0e-4
  seed: 0
  augment: true
eval:
  episodes: 20
  last: 4
