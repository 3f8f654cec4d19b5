# A few steps on tiny synthetic images rendered on the fly: checks that everything runs.
model:
  encoder: resnet18
  decoder_width: 8
data:
  train: synthetic
  synthetic_length: 16
  width: 64
  height: 48
  fov_crop: null
  workers: 0
  val: null
optim:
  batch_size: 4
  epochs: 1
  max_steps: 2
precision: fp32
checkpoint_every: 1
out: runs/smoke
progress: false
