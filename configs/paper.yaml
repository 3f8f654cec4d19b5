# The paper's settings (Xian et al. 2019, section 4.2): ResNet-50 from ImageNet, full-width decoders,
# 384x288 inputs, Adam at 4e-4, batch 8, learning rate halved every 5 epochs. For GPUs.
# The paper's loss weights are in its supplementary material, which we do not have: the defaults
# of LossConfig (alpha_F = 1, alpha_grad = 0.25) are ours.
model:
  encoder: resnet50
  decoder_width: 64
  pretrained: true
data:
  width: 384
  height: 288
  fov_crop: [35.0, 45.0]
  workers: 8
optim:
  lr: 4.0e-4
  batch_size: 8
  epochs: 20
  lr_half_every: 5
out: runs/paper
