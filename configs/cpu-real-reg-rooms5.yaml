# real-lite0-reg continued again from runs/real-lite0-reg-rooms4 (configs/cpu-real-reg-rooms4.yaml:
# 3000 more rooms took our rooms' median from 1.78 to 1.69 and narrowed the gap between rooms seen
# and unseen, docs/results.md "Seven tries not kept") with 3000 rooms more: data/synth_rooms5
# (`uprightnet synth --out data/synth_rooms5 --count 3000 --seed 61 --size 256x192 --workers 2`,
# about 22 minutes here). 9942 rooms, 700 streets, 4800 panorama crops an epoch (1931 steps of 8),
# at a lower rate than the last run, halved every epoch. About 0.7-0.9 s a step on a 2-core CPU,
# 3 epochs in about 80 minutes (planned as 6 halved every 2; cut to 3 after 600 steps so that it
# ends within one session); resumes from its last.pt after any interruption. Measured
# (docs/results.md, "3000 more rooms, again"): our rooms 1.78 / 1.56, the lowest yet, but worse than
# the shipped weights on pano_crops_dev's network and hybrid means: not shipped.
model:
  encoder: efficientnet-lite0
  decoder_width: 16
  pretrained: false  # every weight comes from init
  head: regression
  spatial_head: 32
data:
  train: data/synth_train+data/synth_rooms2+data/synth_rooms3+data/synth_rooms4+data/synth_rooms5+data/synth_streets+panos:../shared/realdata/panos_train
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
  epochs: 3
  lr_half_every: 1
init: runs/real-lite0-reg-rooms4/best.pt
precision: auto
checkpoint_every: 100
out: runs/real-lite0-reg-rooms5
