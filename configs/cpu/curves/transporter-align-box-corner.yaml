# Issue "every scored task learned", item 2: the learning curve of the cpu grid's transporter on
# align-box-corner (half width, 10 demonstrations, seed 0, the grid's demonstrations and test seeds),
# run past the grid's 2 000 iterations to find where it stops rising: a checkpoint every
# 1 000 iterations, each scored on the same 20 test episodes. Trained in evaluated chunks
# (scripts/curve.sh: `tptf run --until`), so that a partial curve can be read and committed;
# the chunks write the checkpoints of one uninterrupted call. 10000 iterations (the issue's floor
# for this model); a run can be extended later if the curve still rises.
name: curve-transporter-align-box-corner-10
task: align-box-corner
scale: cpu
runs_dir: runs
workers: 2
data:
  root: data
  train_episodes: 10
  test_episodes: 20
model:
  name: transporter
  base_width: 32          # half of the original's 64, as the cpu grid
train:
  n_demos: 10
  iterations: 10000
  interval: 1000
  learning_rate: 1.0e-4
  seed: 0
  augment: true
eval:
  episodes: 20
  last: 4
