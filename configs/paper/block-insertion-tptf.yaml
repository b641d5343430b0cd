# One cell of thesis Table 4.1 at the thesis's protocol (GPU scale): TpTf on block-insertion
# with 10 demonstrations, 40 000 iterations, a checkpoint every 1 000, every checkpoint scored on
# 100 test episodes, "L4" over the last four. Another model or task: change `model.name`
# (configs/models/), `task` and `name`. On a 2-core CPU this takes days; see configs/cpu/.
name: paper-tptf-block-insertion-10
task: block-insertion
scale: paper
runs_dir: runs
workers: 2
data:
  root: data
  train_episodes: 1000    # the thesis's largest demo count; runs draw n_demos of them
  test_episodes: 100
model:
  name: tptf
train:
  n_demos: 10
  iterations: 40000
  interval: 1000
  learning_rate: 1.0e-4
  seed: 0
  augment: true
eval:
  episodes: 100
  last: 4
