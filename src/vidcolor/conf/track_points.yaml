# vidcolor track-points video=PATH points=FIRST_FRAME.json|csv [ckpt=PATH] [propagator=...] [out=DIR]
#   points: (x, y) pixels of the first frame, named or numbered (io/points.py). Writes <out>/points.csv,
#   <out>/points.json (x, y, visible, score per frame and point), <out>/overlay.mp4 (points + trails), <out>/strip.png.
defaults:
  - paths: default
  - embedder: vidcolor      # conf/embedder/: vidcolor | random | export | torchscript | onnx | module
  - propagator: cpu_track   # as `track`: a model's stored preset wins unless propagator= is given
  - adapt: none             # conf/adapt/: test-time adaptation to each video (none | colorize | first_mask | both)
  - keypoints: default      # conf/keypoints/: how points become label channels and come back (as eval)
  - flow: default           # conf/flow/: the optical-flow baseline (method=flow; its method only)
  - hydra: default
  - _self_

video: ???
points: ???
annotations: null       # a folder of points files named by frame index (00040.csv / 40.json, frame 0's names):
                        # points given on later frames, output as given and kept as references
# ckpt=PATH | ckpt=random | random_seed | net | device: conf/aliases/embedder.yaml (embedder=... for others)
method: pointer         # pointer | identity | flow (baselines need no ckpt)
max_frames: null
folder_fps: 30.0
trail: 12               # frames of trail drawn behind each point in the overlay
out: outputs/track_points/${now:%Y-%m-%d}_${now:%H-%M-%S}   # the run folder (below): out= needs no writable cwd

hydra:
  run:
    dir: ${out}             # the composed config (.hydra/) and the log go next to the outputs
