# cpu-real continued with an orientation head: the same data and losses, plus the quarter-turn
# cross-entropy on turned square crops of half of every batch (loss.turns), so that a photo taken
# sideways is told from its pixels. Starts from the shipped real-lite0 weights (init), or from a
# later checkpoint of the cpu-real run given as init=PATH.
model:
  encoder: efficientnet-lite0
  decoder_width: 16
  pretrained: false  # every weight comes from init
  orientation_head: true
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
  lr: 2.0e-4
  batch_size: 8
  epochs: 4
  lr_half_every: 2
loss:
  turns: 0.5
init: real-lite0
precision: auto
checkpoint_every: 100
out: runs/cpu-real-turns
