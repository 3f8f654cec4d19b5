# The quarter-turn classifier (model.head=orientation) trained on real photos stored upright as
# well as the panorama crops (issue 38): EfficientNet-Lite0 from ImageNet, cross-entropy of
# loss.turns on turned square crops. Training: the training split of shared/realdata/upright_photos
# (uprightnet.data.photos: Urban100, Sun-Hays80, Kodak24, DICM and one photo in five of BSDS500
# and the ImageNet samples held out) and crops of panos_train (its validation groups held out).
# Validation: the held-out photos first, then crops of the held-out panorama groups.
# Run: uprightnet train configs/cpu-orientation-photos.yaml out=runs/cpu-orientation-photos
model:
  encoder: efficientnet-lite0
  pretrained: true
  head: orientation
data:
  train: photos:../shared/realdata/upright_photos+panos:../shared/realdata/panos_train
  val: photos-val:../shared/realdata/upright_photos+panos-val:../shared/realdata/panos_train
  width: 256
  height: 192
  fov_crop: [30.0, 60.0]
  workers: 1
  photo_length: 1400
  pano_length: 1000
  turn_mix: 0.25
  val_limit: 617
optim:
  lr: 5.0e-4
  batch_size: 16
  epochs: 10
  lr_half_every: 3
loss:
  turns: 1.0
precision: auto
checkpoint_every: 25
out: runs/cpu-orientation-photos
