# real-lite0-reg continued with photometric jitter (colour, tone, blur, noise, JPEG; data.photometric)
# on half of its samples: its 100 real panoramas differ from real photos in white balance, exposure,
# sharpness and compression more than in geometry. From the shipped real-lite0-reg (init); the
# control is the same run with data.photometric=0. Data as configs/cpu-real-reg-streets.yaml
# (uprightnet synth --out data/synth_streets --scene streets --count 700 --seed 21 --size 256x192
# --workers 2; uprightnet synth --out data/synth_train --count 342 --seed 1 --size 256x192 --workers 2).
# About 0.9 s a step on a 2-core CPU.
model:
  encoder: efficientnet-lite0
  decoder_width: 16
  pretrained: false  # every weight comes from init
  head: regression
data:
  train: data/synth_train+data/synth_streets+panos:../shared/realdata/panos_train
  val: panos-val:../shared/realdata/panos_train
  width: 256
  height: 192
  fov_crop: [30.0, 60.0]
  mirror: 0.5
  photometric: 0.5
  workers: 1
  pano_length: 2400
  val_limit: 160
optim:
  lr: 1.0e-4
  batch_size: 8
  epochs: 5
  lr_half_every: 2
init: real-lite0-reg
precision: auto
checkpoint_every: 100
out: runs/real-lite0-reg-photometric
