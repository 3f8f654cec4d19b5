# The quarter-turn classifier (orientation-lite0) continued with our synthetic streets beside the
# rooms and the real panorama crops: it had never seen a synthetic street, and turned an upright
# one of our streets test 90 deg (docs/results.md, "More rooms"). Starts from the shipped weights
# (init). Data: data/synth_train (342 rooms, seed 1), data/synth_rooms2 (`uprightnet synth --out
# data/synth_rooms2 --count 1600 --seed 31 --size 256x192 --workers 2`), data/synth_streets
# (`uprightnet synth --out data/synth_streets --scene streets --count 700 --seed 21 --size 256x192
# --workers 2`). About 1 s a step on a 2-core CPU (315 steps an epoch). Measured (docs/results.md,
# "More rooms"): far better on our synthetic photos, surer where wrong on real ones; not shipped.
model:
  encoder: efficientnet-lite0
  pretrained: false  # every weight comes from init
  head: orientation
data:
  train: data/synth_train+data/synth_rooms2+data/synth_streets+panos:../shared/realdata/panos_train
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
  epochs: 3
  lr_half_every: 2
loss:
  turns: 1.0
init: orientation-lite0
precision: auto
checkpoint_every: 50
out: runs/cpu-orientation-streets
