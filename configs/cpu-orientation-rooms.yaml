# The quarter-turn classifier (orientation-lite0) continued on many more scene layouts: our
# synthetic rooms data/synth_train (342, seed 1) and data/synth_more (`uprightnet synth --out
# data/synth_more --count 4000 --seed 2`) beside the crops of the real panoramas, since the
# shipped classifier learnt its 47 training scene groups better than it generalises
# (docs/model-card.md). Same losses and augmentation; starts from the shipped weights (init).
# Measured (docs/results.md): more accurate in one look, but surer where wrong; not shipped.
model:
  encoder: efficientnet-lite0
  pretrained: false  # every weight comes from init
  head: orientation
data:
  train: data/synth_train+data/synth_more+panos:../shared/realdata/panos_train
  val: panos-val:../shared/realdata/panos_train
  width: 256
  height: 192
  fov_crop: [30.0, 60.0]
  workers: 1
  pano_length: 2400
  val_limit: 320
optim:
  lr: 2.5e-4
  batch_size: 16
  epochs: 4
  lr_half_every: 2
loss:
  turns: 1.0
init: orientation-lite0
precision: auto
checkpoint_every: 50
out: runs/cpu-orientation-rooms
