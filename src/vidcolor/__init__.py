"""vidcolor: tracking emerges by colorizing videos (Vondrick et al., ECCV 2018).

Conventions used everywhere in the package:
- tensors carry shape comments such as ``# B T C H W``; ``D`` is the embedding size (64), ``K`` a number of
  label channels (colors, instances incl. background, keypoints), ``h w`` the feature grid (stride 8).
- keypoints are ``(x, y)`` in pixels of the image as read, 0-based; readers convert their dataset's convention.
- gray network input is L/100 scaled to [-1, 1]; color targets are Lab ``ab``.
"""

__version__ = "0.1.0"
