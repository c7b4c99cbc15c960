# Test-time adaptation (vidcolor/adapt.py): before tracking a video, a copy of the embedder is trained on it.
#   adapt=none (this: the loaded model tracks as it is) | colorize | first_mask | both;  adapt.steps=50 adapt.lr=3e-4
# Every field, with its default (the other options change kind only; docs/adapt_study.md measures them):
kind: none            # none | colorize (Eq. 3 on the video's own clips) | first_mask (frame 0 vs a moved copy) | both
steps: 100            # optimizer steps per video (0: none)
lr: 1.0e-4            # Adam learning rate
params: all           # what adapts: all | head (a clip-wise net's 3D head) | norm (normalization weights only)
clip_len: 4           # colorize: frames per clip (the last is the target, the others its references)
clip_stride: 4        # colorize: frames between clip frames (4 at DAVIS's 24 fps = the 6 fps of training)
clips_per_step: 2     # clips (colorize) and moved copies (first_mask) per step
max_frames: 100       # colorize: clips are drawn from the first N frames of the video
radius: 6             # colorize: the loss's attention radius in cells (the shipped recipe's; null: full softmax)
shift_cells: 4        # first_mask: the moved copy's largest shift, in feature cells
jitter: 0.1           # first_mask: lightness change of the moved copy (contrast, brightness)
match_weight: 1.0     # first_mask: + this x the pointer's cross-entropy at the known match
mask_weight: 1.0      # both: the first-mask loss's weight beside the colorization loss
seed: 0               # every draw (clips, shifts): the same seed gives the same masks
time_limit_sec: null  # stop adapting after this many seconds per video (tracking goes on)
