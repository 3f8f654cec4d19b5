# real-lite0-turns continued with mirrored training samples (data.mirror: half of the synthetic
# rooms and panorama crops are mirrored left to right, normals, K and up vector with them): the
# same 100 panoramas and 342 rooms seen as twice as many scenes. Same losses as cpu-real-turns
# (the quarter-turn head included); starts from the shipped weights.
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
  mirror: 0.5
  workers: 1
  pano_length: 2400
  val_limit: 160
optim:
  lr: 1.0e-4
  batch_size: 8
  epochs: 3
  lr_half_every: 2
loss:
  turns: 0.5
init: real-lite0-turns
precision: auto
checkpoint_every: 100
out: runs/cpu-real-mirror
