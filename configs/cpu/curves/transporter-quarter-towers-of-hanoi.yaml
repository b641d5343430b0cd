# Issue "every scored task learned", item 2: the learning curve of the transporter on
# towers-of-hanoi at a quarter of the paper's width (configs/grid/cpu-quarter.yaml: at half
# width the longer schedules do not fit the issue's budget), 10 demonstrations, seed 0, the
# grid's demonstrations and test seeds, run past the grid's 2 000 iterations to find where it
# stops rising: a checkpoint every 1 000 iterations, each scored on the same 20 test episodes.
# Trained in evaluated chunks (scripts/curve.sh: `tptf run --until`), so that a partial curve
# can be read and committed; the chunks write the checkpoints of one uninterrupted call.
# 10 000 iterations (the issue's floor for this model); extended if the curve still rises:
# at 8 000 the plateau rule still read it as rising (paper/curves.md), so the run goes on to
# 16 000 by rule 2 of results/curves/README.md (a run is extended, never shortened).
name: curve-transporter-quarter-towers-of-hanoi-10
task: towers-of-hanoi
scale: cpu
runs_dir: runs
workers: 2
data:
  root: data
  train_episodes: 10
  test_episodes: 20
model:
  name: transporter
  base_width: 16          # a quarter of the original's 64, as configs/grid/cpu-quarter.yaml
train:
  n_demos: 10
  iterations: 16000
  interval: 1000
  learning_rate: 1.0e-4
  seed: 0
  augment: true
eval:
  episodes: 20
  last: 4
