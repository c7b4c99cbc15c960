# vidcolor track video=PATH mask=FIRST_FRAME.png ckpt=PATH [propagator=crw] [out=DIR]
#   video: a video file (mp4/avi/mkv/webm) or a folder of frames; mask: the first frame's objects as a palette PNG
#   (ids 1..K) or a binary PNG. Writes <out>/masks/%05d.png (palette), <out>/overlay.mp4 and <out>/strip.png.
defaults:
  - paths: default
  - propagator: cpu_track   # the shipped model's setting (chosen on davis-tune); propagator=paper for the paper's
  - hydra: default
  - _self_

video: ???
mask: ???
ckpt: ${paths.default_model}   # a .ckpt from `vidcolor train` (default: the shipped model), or "random"
random_seed: 0
net: {}
method: pointer         # pointer | identity | flow (baselines need no ckpt)
device: auto
max_frames: null        # track only the first N frames
folder_fps: 30.0        # frame rate of a frame folder (for the overlay video)
out: ${paths.output_dir}
flow: {method: farneback, threshold: 0.5, recursive: true}
