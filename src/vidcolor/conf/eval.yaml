# vidcolor eval: track DAVIS segments / JHMDB and BADJA keypoints with one method and score it.
#   vidcolor eval ckpt=outputs/<run>/checkpoints/last.ckpt tasks=[davis,jhmdb,badja]
#   vidcolor eval method=identity            (Table 1 baselines: identity, flow; ckpt=random for random weights)
#   vidcolor eval embedder=onnx embedder.path=EXPORT_DIR     (any embedder of conf/embedder/)
#   vidcolor eval -m propagator.temperature=0.25,0.5,1.0 propagator.window=1,3,5   (sweep -> sweep_table.md)
#   vidcolor eval davis.annotations=3 davis.annotation_choice=suggest   (corrections: J&F with 3 annotated frames;
#     the baselines with the same frames: method=identity davis.annotation_frames=<run>/davis/annotated_frames.json)
# The propagator: a model that stores its inference preset (the shipped one: cpu_track, T 0.05) runs with it unless
# the command line gives propagator=NAME; propagator.KEY=VALUE changes the stored preset. The default below is for
# models that store none (older checkpoints, ckpt=random, embedder=module). See vidcolor/presets.py.
defaults:
  - paths: default
  - embedder: vidcolor      # conf/embedder/: vidcolor | random | export | torchscript | onnx | module
  - propagator: paper       # unless the model stores its preset (above); conf/propagator/*.yaml
  - adapt: none             # conf/adapt/: test-time adaptation to each video (none | colorize | first_mask | both)
  - keypoints: default     # conf/keypoints/: label encoding of keypoints (jhmdb, badja)
  - flow: default          # conf/flow/: the optical-flow baseline (method=flow)
  - hydra: default
  - _self_

method: pointer          # pointer | identity | flow
# ckpt=PATH | ckpt=random | random_weights=true | random_seed | net | device: conf/aliases/embedder.yaml
name: ${method}          # the label in tables and plots
tasks: [davis]           # any of: davis, jhmdb, badja, failures
progress: true

davis:
  root: ${paths.data_dir}/davis-mini
  split: val             # ImageSets/2017/<split>.txt
  sequences: null        # a list to restrict, else the whole split
  db_info: null          # db_info_davis2016.yml for the per-attribute plot (default: <root>/db_info_davis2016.yml)
  overlays: true
  annotations: 1         # a simulated user gives the ground truth of this many frames per sequence, frame 0 first
  annotation_choice: suggest   # suggest (confidence x frames fixed) | uniform | worst (oracle: lowest J) | least_confident
  annotation_frames: null      # <run>/davis/annotated_frames.json: the frames of an earlier run (the baselines)

jhmdb:
  root: ${paths.data_dir}/jhmdb-mini
  videos: null
  split: null            # 1-3: the official split's test videos (<root>/splits/*_test_split<k>.txt; papers report 1)
  protocol: crw          # crw (0.6 x GT-joint-box diagonal, first frame skipped) | bbox (the paper's wording)

badja:
  root: ${paths.data_dir}/badja
  davis_root: ${davis.root}
  sequences: null

failures:                # tracking vs colorization failures on the DAVIS sequences above (paper Sec. 4.5)
  j_threshold: 0.5       # tracking fails when J < this
  color_threshold: null  # colorization fails when the mean ab error in the GT mask > this; null = the median
  max_frames: null       # only the first N frames of each sequence
  num_colors: 16         # ckpt=random only: k-means bins fitted on the first frames

hydra:
  callbacks:
    sweep_table:
      _target_: vidcolor.cli.sweep_table.SweepTable
