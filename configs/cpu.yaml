# Sized for a 2-core CPU: ResNet-18 from scratch with slim decoders at 256x192, bf16 autocast,
# trained on a pre-rendered synthetic set (make it with `uprightnet synth`).
model:
  encoder: resnet18
  decoder_width: 16
  pretrained: false
data:
  train: data/synth_train
  val: data/synth_val
  width: 256
  height: 192
  fov_crop: [35.0, 45.0]
  workers: 1
optim:
  lr: 4.0e-4
  batch_size: 8
  epochs: 20
  lr_half_every: 5
precision: auto
out: runs/cpu
