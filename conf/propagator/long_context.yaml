# The paper's propagator with a longer memory: frame 0 (the ground truth) always in context plus the 10 previous
# frames; each frame embedded once in its causal 4-frame clip (a 12-frame clip per target is too dear).
_target_: vidcolor.propagate.Propagator
window: 10
temperature: 0.5
keep_first: true
topk: null
radius: null
chunk_size: null
embed_mode: causal
input_size: [256, 256]        # as the paper preset
