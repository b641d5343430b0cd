# The GPU check's training run (bundle/gpu-check.sh, issue "the paper scale on a GPU"): the
# paper-size transporter on block-insertion, 10 demonstrations, trained on the GPU for 2 000 iterations
# with a checkpoint every 500; its last checkpoint comes back and is scored here on the CPU
# (`tptf eval --run DIR --data ROOT`, 20 test episodes).
name: gpu-check-transporter-block-insertion-10
task: block-insertion
scale: paper
runs_dir: runs
workers: 1
data:
  root: data
  train_episodes: 10
  test_episodes: 20
model:
  name: transporter               # configs/models/transporter.yaml: the paper size
train:
  n_demos: 10
  iterations: 2000
  interval: 500
  learning_rate: 1.0e-4
  seed: 0
  augment: true
eval:
  episodes: 20
  last: 4
