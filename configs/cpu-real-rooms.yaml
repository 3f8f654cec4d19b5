# real-lite0-turns continued on many more of our synthetic rooms: the compare-budget ablations found
# the rooms-only run better on panorama crops than the 12%-rooms mix (docs/results.md), so here the
# rooms are about two thirds of every epoch (data/synth_train, 342 rooms, seed 1, and
# data/synth_more, `uprightnet synth --out data/synth_more --count 4000 --seed 2`), the rest crops
# of the real upright panoramas; the same losses (orientation head included) and model selection
# on crops of held-out panorama groups. Starts from the shipped real-lite0-turns weights (init).
# Measured (docs/results.md): real photos got worse (validation 9.43 -> 11.14 mean), not shipped.
model:
  encoder: efficientnet-lite0
  decoder_width: 16
  pretrained: false  # every weight comes from init
  orientation_head: true
data:
  train: data/synth_train+data/synth_more+panos:../shared/realdata/panos_train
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
  epochs: 2
  lr_half_every: 1
loss:
  turns: 0.5
init: real-lite0-turns
precision: auto
checkpoint_every: 100
out: runs/cpu-real-rooms
