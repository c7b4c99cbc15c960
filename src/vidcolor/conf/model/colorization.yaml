# The embedding net of Appendix B trained with the colorization loss (Eq. 3); Adam, lr 1e-3 then 1e-4 (Sec. 4.4).
_target_: vidcolor.lit.module.ColorizationModule
net:
  _target_: vidcolor.model.embed.EmbeddingNet
  dim: 64                 # D, the embedding size
  backbone_channels: 256  # ResNet-18 up to layer3, output stride 8
  head_channels: 256      # the 3D conv net
  dilations: [1, 2, 4, 8, 16]
  coords: true            # concatenate the (x, y) location channels before the 3D head (Appendix B)
  temporal: true          # the head mixes the 4 frames of a clip (Appendix B); false: every frame alone
  stride: 8               # output stride (Appendix B: 256x256 -> 32x32); 4: a grid twice as fine (recipe option)
  input: gray             # gray (the paper: L only) | lab (all three Lab channels; with data.channel_dropout)
optimizer:
  _target_: torch.optim.Adam
  _partial_: true
  lr: 0.001
scheduler:
  _target_: torch.optim.lr_scheduler.MultiStepLR
  _partial_: true
  milestones: [60000]     # iterations: lr 1e-3 for the first 60k, then 1e-4
  gamma: 0.1
scheduler_interval: step
centroids_path: ${colors.path}
num_colors: ${colors.k}
reference_frames: 3       # the first 3 frames of a clip are references, the 4th the target
temperature: 1.0          # the pointer's softmax temperature in training
radius: null              # restricted attention in training (|dy|, |dx| <= radius cells); null = the paper's softmax
probe_temperature: 0.5    # validation pointer diagnostics (perplexity, shift probe) at the paper's inference T
objective: pointer        # pointer (Eq. 3) | ab_regression (pointer copies continuous ab, Huber) | single_image (Table 1)
match_weight: 0.0         # > 0: + this x the pointer's cross-entropy at the known match of moved-photo clips
