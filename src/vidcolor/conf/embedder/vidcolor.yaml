# A checkpoint from `vidcolor train` (default: the shipped model, assets/models/cpu_track/model.ckpt): gray L in
# [-1, 1], stride 8, clip-wise 3D head, as trained. The short keys fill it (conf/aliases/embedder.yaml):
# ckpt=PATH, ckpt=random (-> embedder=random), ckpt=<export folder> (-> that export), random_weights=true.
defaults:
  - /aliases/embedder
kind: vidcolor
ckpt: ${ckpt}
random_weights: ${random_weights}
seed: ${random_seed}
net: ${net}
