# One cell of thesis Table 4.2 at the thesis's protocol (GPU scale): one TpTf trained on all ten
# tasks with the sampler S(Φ, κ) of Algorithm 1 (κ = 1), 10 demonstrations per task, 40 000
# iterations in all, a checkpoint every 1 000, each scored on 100 test episodes of every task.
# Other cells: change `multi_task.kappa` (1, 10, 100), `train.n_demos` and `name`.
name: paper-tptf-multi-task-k1-10
multi_task:
  kappa: 1                # tasks: all ten when omitted
scale: paper
runs_dir: runs
workers: 2
data:
  root: data
  train_episodes: 1000    # per task
  test_episodes: 100      # per task
model:
  name: tptf
train:
  n_demos: 10             # per task
  iterations: 40000
  interval: 1000
  learning_rate: 1.0e-4
  seed: 0
  augment: true
eval:
  episodes: 100           # per task and checkpoint
  last: 4
