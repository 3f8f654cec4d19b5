# The second shipped network, real-lite0-reg: the paper's regression baseline (pitch and roll from
# the encoder's pooled deepest features, L1 loss) on EfficientNet-Lite0 from ImageNet, trained on
# the data of real-lite0 (342 synthetic rooms, crops of the 100 training panoramas), half of the
# samples mirrored. The estimator averages its answer with real-lite0-turns' wherever it also asks
# about the mirror image (EstimatorConfig.second_model). About 0.75 s a step on a 2-core CPU.
model:
  encoder: efficientnet-lite0
  decoder_width: 16
  pretrained: true
  head: regression
data:
  train: data/synth_train+panos:../shared/realdata/panos_train
  val: panos-val:../shared/realdata/panos_train
  width: 256
  height: 192
  fov_crop: [30.0, 60.0]
  mirror: 0.5
  workers: 1
  pano_length: 2400
  val_limit: 160
optim:
  lr: 4.0e-4
  batch_size: 8
  epochs: 12
  lr_half_every: 4
precision: auto
checkpoint_every: 100
out: runs/real-lite0-reg
