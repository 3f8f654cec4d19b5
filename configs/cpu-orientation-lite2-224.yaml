# The quarter-turn classifier on EfficientNet-Lite2 at 224 px (issue 38): as cpu-orientation-lite1-224.yaml (the
# same data, held-out photos and panorama groups, schedule and squares), a deeper encoder.
# Run: uprightnet train configs/cpu-orientation-lite2-224.yaml out=runs/cpu-orientation-lite2-224
model:
  encoder: efficientnet-lite2
  pretrained: true
  head: orientation
data:
  train: photos:../shared/realdata/upright_photos+panos:../shared/realdata/panos_train
  val: photos-val:../shared/realdata/upright_photos+panos-val:../shared/realdata/panos_train
  width: 298
  height: 224
  fov_crop: [30.0, 60.0]
  workers: 1
  photo_length: 1400
  pano_length: 1000
  turn_mix: 0.25
  val_limit: 617
optim:
  lr: 5.0e-4
  batch_size: 16
  epochs: 16
  lr_half_every: 5
loss:
  turns: 1.0
precision: auto
checkpoint_every: 25
out: runs/cpu-orientation-lite2-224
