# vidcolor colorize video=PATH ckpt=PATH out=DIR [reference_frames=[0]] [decode=expected] [propagator=paper]
defaults:
  - paths: default             # paths.default_model: the shipped model
  - embedder: vidcolor      # conf/embedder/: vidcolor | random | export | torchscript | onnx | module
  - propagator: paper          # N=3, T=0.5 (paper Sec. 3.3), for models storing no preset: a model's stored
                               # preset (the shipped one: cpu_track) wins unless propagator= is given
  - hydra: default          # the run folder checked before Hydra makes it (conf/hydra/)
  - _self_

video: ???                     # a video file or a folder of frame images
# ckpt=PATH | ckpt=random | random_seed | net | device: conf/aliases/embedder.yaml (embedder=... for others)
out: ???                       # output folder: colorized.mp4, strip.png, color_error.json
reference_frames: [0]          # frames whose true colors are given (the paper: the first frame)
decode: expected               # expected (sum_k p_k centroid_k) | argmax (the most likely bin's centroid)
max_frames: null               # colorize only the first N frames (long videos)
max_side: null                 # resize so the longer image side is at most this many px; null = as read
folder_fps: 30                 # frame rate of a frame folder
num_colors: 16                 # ckpt=random only: k-means bins fitted on the reference frames
strip_columns: 8               # frames shown in strip.png
progress: true                 # tqdm progress bar

hydra:
  run:
    dir: ${out}                # the composed config (.hydra/) and the log go next to the outputs
  job:
    chdir: false
