# Training by colorization (Sec. 3 and Appendix B of the paper).
#   vidcolor train experiment=cpu_smoke                 # ~1 minute on CPU, on ../shared/data/kinetics-mini
#   vidcolor train experiment=paper                     # 400k iterations, batch 32, 256x256, 1 GPU
#   vidcolor train experiment=paper trainer=ddp trainer.devices=4
#   vidcolor train ckpt_path=outputs/train/<run>/checkpoints/last.ckpt   # resume (step, optimizer, scheduler)
defaults:
  - _self_
  - paths: default
  - data: kinetics
  - model: colorization
  - propagator: paper      # used by the tracking-validation callbacks (callbacks=tracking)
  - callbacks: default
  - logger: csv
  - trainer: cpu
  - hydra: default
  - launcher: null
  - experiment: null

seed: 0
ckpt_path: null           # a .ckpt to resume from: global step, optimizer and scheduler state continue exactly

colors:                   # the k-means color bins of Sec. 3.3 (num_colors = 16)
  path: ${paths.output_dir}/centroids.npy   # used if it exists; else fitted on data.root and saved here
  k: 16
  fit: {}                 # extra keyword arguments of vidcolor.data.bins.fit_colors_from_videos
  wait_sec: 3600          # ranks > 0 of a multi-process launch wait this long for rank 0's fit
