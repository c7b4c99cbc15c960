# vidcolor app [app.videos=FOLDER] [app.runs=FOLDER] [app.port=7860]
#   A local web page (Gradio; pip install -e '.[app]'): open a video, mark its first frame (paint, a mask PNG, its
#   DAVIS annotation, or clicked points), track it with any embedder and propagator preset, look at the overlay and
#   J&F, download the masks or points as `track` / `track-points` write them; browse `vidcolor eval` runs.
#   Bound to 127.0.0.1: nothing is shared or fetched. Files are read only from uploads and the folders below.
defaults:
  - paths: default
  - hydra: default
  - _self_

app:
  host: 127.0.0.1
  port: 7860
  videos: null                 # a folder of videos (first-frame masks <name>.png beside them) or a DAVIS root
  davis_resolution: 480p       # a DAVIS root's JPEGImages/<resolution>/
  runs: [outputs/eval, multirun/eval]   # folders of `vidcolor eval` runs and sweeps (one folder or a list)
  models: ["${paths.root_dir}/assets/models", outputs/train]  # checkpoints and export folders offered (one folder or a list)
  max_frames: 300              # a job tracking more frames is refused with a message
  open_browser: false
out: ${paths.output_dir}       # job folders: <out>/jobs/<n>/ (the masks, overlay and strip of each run)
