# How keypoints become label channels and come back (Section 3.3; tasks/keypoints.py).
encode: binary         # binary (the paper) | gaussian
sigma: 1.0             # gaussian width in feature-grid cells
decode: argmax         # argmax | soft_topk
