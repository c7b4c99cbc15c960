# DINO's label propagation (Caron et al. 2021, facebookresearch/dino eval_video_segmentation.py, after UVC), every
# rule of the script: frames resized (OpenCV bilinear) so the short side is 480 and the long side a multiple of 64
# (854x480 -> 832x480); unit-length features; affinity exp(f_i . f_j / 0.1), i.e. the softmax at T = 0.1; a target
# position sees only the (2*12+1)^2 square around it in every context frame, the first one included; the top-5
# over all context positions together; context = the first frame + the 7 previous frames, their SOFT label maps
# kept (no arg-max in between); the first mask reaches the grid by nearest neighbour (its read_seg); the target's
# map is up-sampled bilinearly by the feature stride, each object channel min-max normalized, arg-maxed, and the ids
# resized to the frame size by nearest neighbour. A 2D embedder (embedder=vit) embeds each frame alone, as DINO;
# the vidcolor net embeds each frame once in its causal clip (as crw: an 9-frame clip per target is too dear).
# DINO normalizes input with std 0.228 for red (not ImageNet's 0.229): embedder=vit embedder.std=[0.228,0.224,0.225].
# Held against a plain-torch transcription of the script's loop: tests/test_protocols.py.
_target_: vidcolor.propagate.Propagator
window: 7
temperature: 0.1
keep_first: true
topk: 5
topk_ties: true        # every value equal to the 5th kept too (aff[aff < kth] = 0)
radius: 12
radius_shape: square
radius_first: true      # the first frame is restricted to the square too (unlike CRW's long memory)
normalize: true
chunk_size: null
embed_mode: causal
input_size: null
input_short_side: 480
input_multiple: 64
input_interpolation: linear
labels_down: nearest
labels_up: stride
minmax: true
dilation: 1
