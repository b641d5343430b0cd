# TpTf-xs (thesis §3.3, Table 4.3): TpTf with a smaller embedding, everything else equal.
# 10.30M params / 10.42 GMACs under the thesis convention (Table 4.3: 10.41M / 10.50G).
kind: tptf-xs
backbone:
  height: 320
  width: 160
  patch_size: 8
  dim: 384                # 2/3 of TpTf's 576
  depth: 4
  mlp_ratio: 5
  head_stages: 1
  head_blocks: 1
  head_mlp_ratio: 2
  feature_channels: 3
attention:
  head_dim: 48            # 8 heads in the encoder, 4 in the head stages
transport:
  crop_size: 64
  n_rotations: 36
  interp: nearest
  crop_strategy: window
  correlation: fft
  logit_scale: inv-sqrt-d  # place logits / sqrt(C c^2): a choice the thesis does not state (results/diagnosis)
