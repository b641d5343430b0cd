# The Transporter Networks baseline (docs/benchmark.md §12): three ResNet43-8s, 29.50M parameters.
kind: transporter
base_width: 64          # ResNet43-8s first-stage width of the original
feature_channels: 3     # key/query output channels
transport:
  crop_size: 64         # crop around the pick; the observation is padded by 32
  n_rotations: 36       # 10-degree bins
  interp: nearest       # the original samples rotated crops nearest-neighbour
  crop_strategy: window # sample only the crop (same values as rotating the whole image)
  correlation: fft      # same values as the original's conv2d, much cheaper backward
