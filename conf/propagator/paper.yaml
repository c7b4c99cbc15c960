# The paper's propagator (Section 3.3): the N = 3 previous frames, inference temperature T = 0.5, softmax over all
# positions of the context frames, context embedded with the target as one clip (as in training). No extras.
_target_: vidcolor.propagate.Propagator
window: 3
temperature: 0.5
keep_first: false
topk: null
radius: null
chunk_size: null
embed_mode: clip
