# TpTf (thesis §3.3): one attention encoder on the scene, three heads of patch expansion.
# The thesis publishes no hyper-parameters; these land within 0.4% of Table 4.3 under its
# counting convention (22.97M params / 23.24 GMACs vs 23.05M / 23.33G). See the tptf crate docs.
kind: tptf
backbone:
  height: 320             # the Ravens observation; the stem gives a 40x20 token grid
  width: 160
  patch_size: 8           # 800 encoder tokens: attention over all of them stays cheap
  dim: 576                # embedding width (TpTf-xs: 2/3 of it)
  depth: 4                # encoder blocks
  mlp_ratio: 5            # encoder MLP hidden width 2880
  head_stages: 1          # one patch expansion per head: 80x40 tokens (96x56 padded), width 288
  head_blocks: 1          # one encoder block after it
  head_mlp_ratio: 2
  feature_channels: 3     # key/query map channels, as the Transporter's
attention:
  head_dim: 48            # 12 heads in the encoder, 6 in the head stages
transport:
  crop_size: 64           # crop of the query map around the pick; the token grid is padded by 4
  n_rotations: 36         # 10-degree bins
  interp: nearest         # as the original agent's rotated crops
  crop_strategy: window   # sample only the crop (same values as rotating the whole map)
  correlation: fft        # same values as conv2d, much cheaper backward
  logit_scale: inv-sqrt-d # place logits / sqrt(C c^2): a choice the thesis does not state (results/diagnosis)
