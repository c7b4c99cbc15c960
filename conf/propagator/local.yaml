# The paper's propagator restricted to a local square window (|dy|, |dx| <= 12 cells, i.e. +-96 px at stride 8) and
# top-10, for speed and to stop labels jumping to far-away look-alikes.
_target_: vidcolor.propagate.Propagator
window: 3
temperature: 0.5
keep_first: false
topk: 10
radius: 12
radius_shape: square
chunk_size: null
embed_mode: clip
input_size: [256, 256]        # as the paper preset
