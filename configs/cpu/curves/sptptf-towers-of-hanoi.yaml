# Issue "every scored task learned", item 2: the learning curve of the cpu grid's sptptf on
# towers-of-hanoi (half width, 10 demonstrations, seed 0, the grid's demonstrations and test seeds),
# run past the grid's 2 000 iterations to find where it stops rising: a checkpoint every
# 1 000 iterations, each scored on the same 20 test episodes. Trained in evaluated chunks
# (scripts/curve.sh: `tptf run --until`), so that a partial curve can be read and committed;
# the chunks write the checkpoints of one uninterrupted call. 20000 iterations (the issue's floor
# for this model); a run can be extended later if the curve still rises.
name: curve-sptptf-towers-of-hanoi-10
task: towers-of-hanoi
scale: cpu
runs_dir: runs
workers: 2
data:
  root: data
  train_episodes: 10
  test_episodes: 20
model:
  name: sptptf
  # half of the paper size's width 384, the cpu grid's heads (configs/grid/cpu.yaml)
  backbone: {dim: 192, head_stages: 2, head_block_stages: 1}
train:
  n_demos: 10
  iterations: 20000
  interval: 1000
  learning_rate: 1.0e-4
  seed: 0
  augment: true
eval:
  episodes: 20
  last: 4
