# real-lite0-reg continued with five times the synthetic rooms: the network alone was 2.25 deg
# median on our test rooms (target 1.5) after seeing only 342 of them. From the shipped
# real-lite0-reg (init), with 1600 more rooms beside the 342 and the streets, and more panorama
# crops per epoch (3200) so that real photos stay over half of each epoch. Data as
# configs/cpu-real-reg-photometric.yaml, plus
# uprightnet synth --out data/synth_rooms2 --count 1600 --seed 31 --size 256x192 --workers 2
# (about 12 minutes here). About 0.8 s a step on a 2-core CPU (730 steps an epoch).
model:
  encoder: efficientnet-lite0
  decoder_width: 16
  pretrained: false  # every weight comes from init
  head: regression
data:
  train: data/synth_train+data/synth_rooms2+data/synth_streets+panos:../shared/realdata/panos_train
  val: panos-val:../shared/realdata/panos_train
  width: 256
  height: 192
  fov_crop: [30.0, 60.0]
  mirror: 0.5
  photometric: 0.5
  workers: 1
  pano_length: 3200
  val_limit: 160
optim:
  lr: 1.0e-4
  batch_size: 8
  epochs: 4
  lr_half_every: 2
init: real-lite0-reg
precision: auto
checkpoint_every: 100
out: runs/real-lite0-reg-rooms
