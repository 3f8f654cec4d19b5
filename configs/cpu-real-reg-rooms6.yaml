# real-lite0-reg continued from runs/real-lite0-reg-rooms5 (configs/cpu-real-reg-rooms5.yaml: our
# rooms 1.78 / 1.56 but worse on the real panorama crops, while the share of real crops in an epoch
# fell from 51% to 31%; docs/results.md "3000 more rooms, again") with as many real panorama crops
# as synthetic images again: the same 10642 rooms and streets, 10400 crops of the training
# panoramas an epoch (2630 steps of 8), Adam 3e-5 halved every epoch. About 0.7-1.1 s a step on a
# 2-core CPU (40 minutes an epoch); resumes from its last.pt after any interruption. Its second
# epoch (best.pt at step 5260) is the shipped real-lite0-reg (docs/results.md "Half real crops",
# docs/model-card.md); the third, run afterwards, was worse on the held-out crops and streets. Needs
# runs/real-lite0-reg-rooms5/best.pt (`uprightnet train configs/cpu-real-reg-rooms5.yaml`).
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
  pano_length: 10400
  val_limit: 160
optim:
  lr: 3.0e-5
  batch_size: 8
  epochs: 3
  lr_half_every: 1
init: runs/real-lite0-reg-rooms5/best.pt
precision: auto
checkpoint_every: 100
out: runs/real-lite0-reg-rooms6
