# One budget for the baselines and ablations (benchmarks/ablations.py): the cpu-real setting
# (EfficientNet-Lite0 from ImageNet, synthetic rooms + real panorama crops, 256x192) for two epochs
# (684 steps of 8). Every variant is this file plus a few overrides; only the head, the losses or
# the representation change.
model:
  encoder: efficientnet-lite0
  decoder_width: 16
  pretrained: true
data:
  train: data/synth_train+panos:../shared/realdata/panos_train
  val: panos-val:../shared/realdata/panos_train
  width: 256
  height: 192
  fov_crop: [30.0, 60.0]
  workers: 1
  pano_length: 2400
  val_limit: 160
optim:
  lr: 4.0e-4
  batch_size: 8
  epochs: 2
  lr_half_every: 2
precision: auto
checkpoint_every: 100
out: runs/compare/uprightnet
