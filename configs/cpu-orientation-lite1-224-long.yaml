# The shipped quarter-turn classifier's recipe (cpu-orientation-lite1-224.yaml: EfficientNet-Lite1
# on 224-px squares, the same data, the same held-out photos and panorama groups) on a schedule
# about twice as long: 30 epochs, the rate halved every 9 (issue 38; the shipped run's held-out
# accuracy was still rising at its epoch 15 of 16). About 70 minutes on a 2-core AMD EPYC with
# AVX-512 BF16. Run: uprightnet train configs/cpu-orientation-lite1-224-long.yaml
model:
  encoder: efficientnet-lite1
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
  epochs: 30
  lr_half_every: 9
loss:
  turns: 1.0
precision: auto
checkpoint_every: 25
out: runs/cpu-orientation-lite1-224-long
