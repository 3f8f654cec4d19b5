# real-lite0-reg with a spatial head (model.spatial_head: the deepest features also seen on a 6 x 8
# grid, so that the head knows where the horizon's cues are, not only what they are). Two stages:
# 1. python scripts/fit_spatial_head.py configs/cpu-real-reg-spatial.yaml --source PREVIOUS: the
#    previous release's real-lite0-reg (PREVIOUS: `git show a940cec:uprightnet/weights/uprightnet-real-lite0-reg.pt`)
#    with its encoder frozen, its features of two epochs of this config's training view cached and
#    the heads (the pooled one and the spatial one) fitted on them (about 10 minutes here), written
#    to runs/real-lite0-reg-spatial-init.pt: the shipped weights (docs/results.md, "A spatial head");
# 2. uprightnet train configs/cpu-real-reg-spatial.yaml: the whole network from there, at a low
#    rate, on the data of configs/cpu-real-reg-rooms3.yaml (the 3942 rooms, 700 streets and 4800
#    panorama crops an epoch). About 0.8 s a step on a 2-core CPU (1180 steps an epoch). Measured
#    after 3 of its 4 epochs (stage 1 made from the previous run's float32 weights): no better than
#    stage 1 alone on the held-out crops and streets, so not shipped.
model:
  encoder: efficientnet-lite0
  decoder_width: 16
  pretrained: false  # every weight comes from init
  head: regression
  spatial_head: 32
data:
  train: data/synth_train+data/synth_rooms2+data/synth_rooms3+data/synth_streets+panos:../shared/realdata/panos_train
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
  lr: 5.0e-5
  batch_size: 8
  epochs: 4
  lr_half_every: 1
init: runs/real-lite0-reg-spatial-init.pt
precision: auto
checkpoint_every: 100
out: runs/real-lite0-reg-spatial
