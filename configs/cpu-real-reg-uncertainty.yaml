# The uncertainty head of real-lite0-reg (issue 39): the shipped network with model.uncertainty,
# its encoder and angle heads frozen, the log of the Laplace scale of its pitch and roll errors
# fitted by their likelihood on crops of the 100 training panoramas (mirrored and jittered as
# training draws them). Run: python scripts/fit_spatial_head.py configs/cpu-real-reg-uncertainty.yaml
# --source real-lite0-reg --only log_scale (writes runs/real-lite0-reg-uncertainty.pt).
model:
  encoder: efficientnet-lite0
  decoder_width: 16
  pretrained: false  # every weight comes from the source
  head: regression
  spatial_head: 32
  uncertainty: true
data:
  train: panos:../shared/realdata/panos_train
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
  epochs: 1
init: runs/real-lite0-reg-uncertainty.pt
precision: auto
out: runs/real-lite0-reg-uncertainty
