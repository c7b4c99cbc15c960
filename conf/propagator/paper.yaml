# The paper's propagator (Section 3.3): the N = 3 previous frames, inference temperature T = 0.5, softmax over all
# positions of the context frames, context embedded with the target as one clip (as in training). No extras.
# input_size: the paper's network sees 256x256 frames (Sec. 3.4, "inputs ... down-sampled to 256 x 256"; only the
# frame rate is said to change at inference), so frames are embedded at 256x256 (a 32x32 grid) and labels go back
# to the image size. propagator.input_size=null embeds frames as read (480p -> 60x107), as later work does.
_target_: vidcolor.propagate.Propagator
window: 3
temperature: 0.5
keep_first: false
topk: null
radius: null
chunk_size: null
embed_mode: clip
input_size: [256, 256]
dilation: 1             # context frames t-d, t-2d, ..: 1 = the previous frames (paper)
backward: none          # annotations given ahead: also propagate back from each later one (distance|confidence merge)
