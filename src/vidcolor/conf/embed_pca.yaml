# vidcolor embed-pca video=PATH ckpt=PATH out=DIR
defaults:
  - paths: default             # paths.default_model: the shipped model
  - embedder: vidcolor      # conf/embedder/: vidcolor | random | export | torchscript | onnx | module
  - hydra: default          # the run folder checked before Hydra makes it (conf/hydra/)
  - _self_

video: ???                     # a video file or a folder of frame images
# ckpt=PATH | ckpt=random | random_seed | net | device: conf/aliases/embedder.yaml (embedder=... for others)
out: ???                       # output folder: pca.mp4 (frame | PCA), pca_strip.png
max_frames: null               # only the first N frames (long videos)
max_side: null                 # resize so the longer image side is at most this many px; null = as read
folder_fps: 30                 # frame rate of a frame folder
clip_len: 4                    # frames embedded together (the training clip length; the head is 3D over time)
percentiles: [1.0, 99.0]       # robust range of each principal component mapped to [0, 255]
strip_columns: 8
progress: true

hydra:
  run:
    dir: ${out}
  job:
    chdir: false
