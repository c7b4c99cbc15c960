# @package _global_
# The short keys of earlier command lines, brought in by every conf/embedder option and mapped onto the group by
# vidcolor.embedders.resolve: ckpt=PATH (a checkpoint, or an export folder), ckpt=random, random_weights=true,
# +net.dim=16. Shared by eval, track, track-points, colorize and embed-pca.
ckpt: ${paths.default_model}   # embedder=vidcolor's checkpoint (default: the shipped model); "random": random weights
random_weights: false          # true: ckpt's architecture with random weights (the no-learning reference)
random_seed: 0                 # seed of random weights (colorize and eval failures: also of their k-means bins)
net: {}                        # ckpt=random / embedder=random: EmbeddingNet arguments (+net.dim=16)
device: auto                   # auto | cpu | cuda
