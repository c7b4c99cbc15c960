# CRW's label propagation (Jabri et al. 2020, videowalk code/test.py and its README command:
# --topk 10 --videoLen 20 --radius 12 --temperature 0.05): the first frame ("long memory", exempt from the radius)
# plus the 20 previous frames, top-10 logits per target position, L2-normalized embeddings. CRW's radius is a disc
# (Euclidean distance < 12 on the feature grid); ours is dy^2 + dx^2 <= r^2, which also admits the 4 cells at
# exactly 12 on the axes. Unlike CRW we do not pad the first 20 targets' context with copies of frame 0.
# CRW's test.py exactly (held against a transcription of its loop, tests/test_protocols.py):
#   propagator=crw propagator.pad_first=true propagator.radius_shape=disc_open
# T = 0.05 is CRW's training temperature (its embeddings are unit vectors); with raw inner products try 0.5.
# Causal embeddings: a 22-frame clip per target would be too dear.
_target_: vidcolor.propagate.Propagator
window: 20
temperature: 0.05
keep_first: true
topk: 10
radius: 12
radius_shape: disc
radius_first: false
normalize: true
chunk_size: null
embed_mode: causal
input_size: null        # CRW embeds DAVIS at 480p as read
dilation: 1             # context frames t-d, t-2d, ..: 1 = the previous frames (paper)
