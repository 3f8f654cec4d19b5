# The quarter-turn classifier (model.head=orientation): EfficientNet-Lite0 from ImageNet, trained
# on turned square crops (loss.turns) of the same real panoramas and synthetic rooms as the
# up-vector networks, so that a photo taken sideways or upside down without EXIF is told from its
# pixels. Shipped as the registry's "orientation-lite0"; the estimator asks it about all four
# turns of the photo's centre square (uprightnet.models.orientation.turn_probabilities).
# This variant: half of the training squares are two upright scenes side by side (data.turn_mix),
# so that no one scene fills a square (the shipped classifier learnt its 100 panoramas by heart).
model:
  encoder: efficientnet-lite0
  pretrained: true
  head: orientation
data:
  train: data/synth_train+panos:../shared/realdata/panos_train
  val: panos-val:../shared/realdata/panos_train
  width: 256
  height: 192
  fov_crop: [30.0, 60.0]
  workers: 1
  pano_length: 2400
  turn_mix: 0.5
  val_limit: 320
optim:
  lr: 5.0e-4
  batch_size: 16
  epochs: 8
  lr_half_every: 3
loss:
  turns: 1.0
precision: auto
checkpoint_every: 50
out: runs/cpu-orientation-mix
