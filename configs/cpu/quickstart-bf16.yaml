# The quickstart (configs/cpu/quickstart.yaml) in bf16: the same run but for `precision: bf16`
# (convolutions and linear layers in bfloat16 over fp32 master weights, core/src/precision.rs),
# to check that bf16 learns as well: it must reach the same 80% bar. Fast only on CPUs with
# bf16 units (AVX512-BF16 or AMX) or on a GPU; emulated, and slower than fp32, elsewhere.
name: quickstart-sptptf-bf16-block-insertion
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
precision: bf16
eval:
  episodes: 20
  last: 4
