# The first quickstart (until 2026-12): the Transporter on block-insertion at a CPU-sized
# scale, 53 minutes on a 2-core CPU; its run is results/quickstart-transporter/. The README's
# main command is configs/cpu/quickstart.yaml now (SpTpTf, about a quarter of the time). Differences from the thesis's protocol, all for a 2-core CPU: ResNet43-8s at half
# width (base 32 instead of 64, about 1/4 of the MACs), 10 demonstrations, 1 200 iterations
# instead of 40 000, a checkpoint every 300, 20 test episodes. Crop 64, 36 rotations,
# augmentation and the optimiser are the original's.
name: quickstart-transporter-block-insertion
task: block-insertion
scale: cpu
runs_dir: runs
workers: 2
data:
  root: data
  train_episodes: 10
  test_episodes: 20
model:
  name: transporter       # configs/models/transporter.yaml at half width
  base_width: 32
train:
  n_demos: 10
  iterations: 1200
  interval: 300
  learning_rate: 1.0e-4
  seed: 0
  augment: true
eval:
  episodes: 20
  last: 4
