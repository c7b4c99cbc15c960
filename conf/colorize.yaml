# vidcolor colorize video=PATH ckpt=PATH out=DIR [reference_frames=[0]] [decode=expected] [propagator=paper]
defaults:
  - paths: default             # paths.default_model: the shipped model
  - propagator: paper          # window N=3, temperature T=0.5 (paper Sec. 3.3); conf/propagator/*.yaml
  - _self_

video: ???                     # a video file or a folder of frame images
ckpt: ${paths.default_model}   # a .ckpt written by `vidcolor train` (default: the shipped model), or `random`
out: ???                       # output folder: colorized.mp4, strip.png, color_error.json
reference_frames: [0]          # frames whose true colors are given (the paper: the first frame)
decode: expected               # expected (sum_k p_k centroid_k) | argmax (the most likely bin's centroid)
max_frames: null               # colorize only the first N frames (long videos)
max_side: null                 # resize so the longer image side is at most this many px; null = as read
folder_fps: 30                 # frame rate of a frame folder
num_colors: 16                 # ckpt=random only: k-means bins fitted on the reference frames
net: {}                        # ckpt=random only: EmbeddingNet arguments (add keys: +net.dim=16)
random_seed: 0                 # seed of the random-weights net (and of the k-means bins)
device: auto                   # auto | cpu | cuda
strip_columns: 8               # frames shown in strip.png
progress: true                 # tqdm progress bar

hydra:
  run:
    dir: ${out}                # the composed config (.hydra/) and the log go next to the outputs
  job:
    chdir: false
