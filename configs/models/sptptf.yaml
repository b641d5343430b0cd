# SpTpTf (thesis §3.4): TpTf-xs with every attention mixer replaced by the spectral mixer of
# eq. 3.8-3.10 (learnable complex filters over token grid x features).
# 15.32M params / 7.12 GMACs under the thesis convention (Table 4.3: 15.12M / 7.12G).
kind: sptptf
backbone:
  height: 320             # the filters are sized for this observation's token grids
  width: 160
  patch_size: 8
  dim: 384                # TpTf-xs's width
  depth: 4
  mlp_ratio: 5
  head_stages: 1
  head_blocks: 1
  head_mlp_ratio: 2
  feature_channels: 3
spectral:
  init_std: 0.02          # normal init of the real and imaginary filter parts (as GFNet)
transport:
  crop_size: 64
  n_rotations: 36
  interp: nearest
  crop_strategy: window
  correlation: fft
  logit_scale: inv-sqrt-d  # place logits / sqrt(C c^2): a choice the thesis does not state (results/diagnosis)
