# The same net with random weights (the paper's no-learning reference): the net of `net` (EmbeddingNet arguments;
# {} = the paper's), or with embedder.ckpt=PATH that checkpoint's architecture (its color bins kept).
defaults:
  - /aliases/embedder
kind: random
ckpt: null
seed: ${random_seed}
net: ${net}
