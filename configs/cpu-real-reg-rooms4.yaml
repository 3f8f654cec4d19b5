# real-lite0-reg continued from runs/real-lite0-reg-spatial2 (the shipped weights after 4 epochs at
# Adam 1e-4 halved every epoch: docs/results.md, "Five tries not kept") with 3000 more rooms: the
# shipped network's error on 100 of its own training rooms is 1.83 / 1.44 deg against 2.45 / 2.22
# on 100 new ones rendered alike (seed 3 at 256x192), so it has learnt its rooms more than rooms.
# Data: those of configs/cpu-real-reg-spatial.yaml and data/synth_rooms4 (`uprightnet synth --out
# data/synth_rooms4 --count 3000 --seed 51 --size 256x192 --workers 2`, about 30 minutes here):
# 6942 rooms, 700 streets, 4800 panorama crops an epoch, 1555 steps of 8. About 0.7 s a step on a
# 2-core CPU.
model:
  encoder: efficientnet-lite0
  decoder_width: 16
  pretrained: false  # every weight comes from init
  head: regression
  spatial_head: 32
data:
  train: data/synth_train+data/synth_rooms2+data/synth_rooms3+data/synth_rooms4+data/synth_streets+panos:../shared/realdata/panos_train
  val: panos-val:../shared/realdata/panos_train
  width: 256
  height: 192
  fov_crop: [30.0, 60.0]
  mirror: 0.5
  photometric: 0.5
  workers: 1
  pano_length: 4800
  val_limit: 160
optim:
  lr: 1.0e-4
  batch_size: 8
  epochs: 4
  lr_half_every: 1
init: runs/real-lite0-reg-spatial2/best.pt
precision: auto
checkpoint_every: 100
out: runs/real-lite0-reg-rooms4
