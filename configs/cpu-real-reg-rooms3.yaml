# real-lite0-reg continued once more, on twice the synthetic rooms: 1942 rooms took the network
# alone on our test rooms from 2.25 to 1.99 deg median (target 1.5) with validation still falling.
# From the shipped real-lite0-reg (init, itself configs/cpu-real-reg-rooms.yaml), with 2000 more
# rooms beside the 1942 and the streets, and 4800 panorama crops an epoch so that real photos stay
# about half of each epoch. Data as configs/cpu-real-reg-rooms.yaml, plus
# uprightnet synth --out data/synth_rooms3 --count 2000 --seed 41 --size 256x192 --workers 2
# (about 20 minutes here). About 0.7-0.8 s a step on a 2-core CPU (1180 steps an epoch, 64 minutes
# for the 4 epochs).
model:
  encoder: efficientnet-lite0
  decoder_width: 16
  pretrained: false  # every weight comes from init
  head: regression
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
  lr: 1.0e-4
  batch_size: 8
  epochs: 4
  lr_half_every: 2
init: real-lite0-reg
precision: auto
checkpoint_every: 100
out: runs/real-lite0-reg-rooms3
