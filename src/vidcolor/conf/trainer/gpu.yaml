defaults:
  - cpu
  - _self_
accelerator: gpu
devices: 1
precision: bf16-mixed     # the net in bf16; the pointer and the loss stay in float32 (loss.colorization_loss)
benchmark: true           # fixed input size: let cuDNN pick its kernels once
speed:                    # vidcolor.lit.speed.DeviceSpeed (not Trainer arguments)
  channels_last: true     # the backbone's convolutions in NHWC memory
  compile: false          # torch.compile the net (the first steps take the compilation's time)
  compile_mode: null      # e.g. max-autotune
