# vidcolor track video=PATH mask=FIRST_FRAME.png ckpt=PATH [propagator=crw] [out=DIR]
#   video: a video file (mp4/avi/mkv/webm) or a folder of frames; mask: the first frame's objects as a palette PNG
#   (ids 1..K) or a binary PNG. Writes <out>/masks/%05d.png (palette), <out>/overlay.mp4 and <out>/strip.png,
#   frame by frame (memory does not grow with the video's length), and confidence.csv / confidence.png (the
#   pointer's confidence per frame and the frames to fix next).
# vidcolor track video=PATH [mask=FIRST.png] annotations=DIR: masks on any frames (DIR/00040.png, ...): corrections.
# vidcolor track video=FOLDER [ckpt=PATH] out=DIR
#   FOLDER: a DAVIS root (JPEGImages/480p/<seq>/, Annotations/480p/<seq>/00000.png) or videos / frame folders each
#   with its first-frame mask beside it (<name>.mp4 + <name>.png). Writes <out>/<name>/ per video (done.json last,
#   with the settings; a rerun skips videos finished with the same settings and stops at those finished with other
#   settings unless overwrite=true); a failed video is one line, the rest go on, exit status 1 if any failed.
# The propagator: the model's stored inference preset (the shipped model: cpu_track) unless the command line gives
# propagator=NAME (propagator.KEY=VALUE changes the stored one); the default below for models that store none.
defaults:
  - paths: default
  - embedder: vidcolor      # conf/embedder/: vidcolor | random | export | torchscript | onnx | module
  - propagator: cpu_track   # for models storing no preset; a model's stored preset wins unless propagator= is given
  - adapt: none             # conf/adapt/: test-time adaptation to each video (none | colorize | first_mask | both)
  - flow: default           # conf/flow/: the optical-flow baseline (method=flow)
  - hydra: default
  - _self_

video: ???
mask: null              # the first frame's mask (one video; a folder's masks lie beside its videos)
annotations: null       # one video: a folder of masks of any frames, PNGs named by frame index (00040.png): each
                        # is output as given and stays a reference for the rest of the video (corrections)
# ckpt=PATH | ckpt=random | random_seed | net | device: conf/aliases/embedder.yaml (embedder=... for others)
method: pointer         # pointer | identity | flow (baselines need no ckpt)
max_frames: null        # track only the first N frames
folder_fps: 30.0        # frame rate of a frame folder (for the overlay video)
out: outputs/track/${now:%Y-%m-%d}_${now:%H-%M-%S}   # the run folder (below): out= needs no writable cwd
davis_resolution: 480p  # the JPEGImages/<resolution>/ of a DAVIS root given as video=
overwrite: false        # a folder rerun: true redoes the videos finished with other settings (else it stops, one line);
                        # one video: true replaces an out/masks/ holding files an earlier track run did not write

hydra:
  run:
    dir: ${out}             # the composed config (.hydra/) and the log go next to the outputs
