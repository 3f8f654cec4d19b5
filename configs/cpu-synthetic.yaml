# One command on a CPU, no data to prepare: synthetic rooms rendered on the fly (2 render workers),
# ResNet-18 with slim decoders at 256x192, bf16 autocast. Rendering (~0.5 s a sample per worker)
# is the bottleneck; pre-rendering with `uprightnet synth` and configs/cpu.yaml trains faster.
model:
  encoder: resnet18
  decoder_width: 16
data:
  train: synthetic
  synthetic_seed: 1
  synthetic_length: 20000
  val: null
  width: 256
  height: 192
  fov_crop: [35.0, 45.0]
  workers: 2
optim:
  epochs: 4
  lr_half_every: 1
out: runs/cpu-synthetic
