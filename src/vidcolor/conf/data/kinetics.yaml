# Unlabelled Kinetics-style videos <root>/<split>/<class>/<video>; 4 gray frames at 6 fps, 256x256 (Sec. 4.4).
_target_: vidcolor.data.datamodule.KineticsClips
root: ${oc.env:VIDCOLOR_KINETICS,${paths.data_dir}/kinetics}
split: train
val_fraction: 0.1         # held-out videos for val/loss, val/acc (0: no validation)
num_frames: 4             # reference_frames (3) + the target
fps: 6.0
size: 256                 # network input H = W; the ab targets are at size / the net's stride (train passes it)
batch_size: 32
clips_per_epoch: 32000    # an "epoch" (validation period) = 1000 iterations at batch 32
num_workers: 8
multiprocessing_context: spawn  # how workers start: spawn, forkserver or fork (fork can hang: datamodule.py)
persistent_workers: true  # spawned workers start once per run, not every epoch (the clips are the same)
prefetch_factor: null     # batches loaded ahead per worker (null: PyTorch's 2)
pin_memory: false         # page-locked batches for a fast copy to a GPU (experiment=paper turns it on)
color_on_device: false    # workers send uint8 RGB, the model makes gray and ab after the transfer (same batch,
                          # bit-equal Lab; experiment=paper turns it on). Not with gray_jitter, input=lab, flow_teacher
augment: false            # the paper mentions no augmentation
exclude_videos: null      # names left out of training and validation (class/video.mp4, video.mp4 or video): e.g.
                          # the davis-tune videos (conf/experiment/cpu_track_unseen.yaml)
seed: ${seed}
# Recipe options, all off here (the paper's setting); see conf/experiment/ for the runs that use them.
target_shift: 0.0         # the target frame's crop moved by up to this fraction of the references' crop (x, y)
target_scale: 0.0         # ... and scaled by up to 1 + this (log-uniform)
photo_prob: 0.0           # fraction of clips made from ONE frame under a known random motion (data.augment.photo_clip)
photo_shift: 0.05         # their velocity: up to this fraction of the crop's side per frame
photo_scale: 0.05         # their zoom: up to 1 + this per frame
gray_jitter: 0.0          # per-frame photometric change of the gray input only (augment.jitter_lightness; 0: off)
rescale: null             # [min, max]: each clip rescaled (aspect kept) to a random short side in that range, then
                          # square crops of `size` px with no resize (objects at the scale of frames as read)
channel_dropout: 0.0      # with model.net.input=lab: each training frame, with this probability, has one of its
                          # three Lab input channels zeroed (an information bottleneck of later trackers; 0: off)
flow_teacher: null        # dis | farneback: real clips also get flow-taught matches (OpenCV flow, forward-backward
                          # checked; data.flow_teacher): the pointer's cross-entropy at them with model.match_weight
layered_prob: 0.0         # fraction of clips made of layered synthetic motion (data.layered: segments of a photo
                          # moving over a frame of the clip, exact matches; the match loss with model.match_weight)
layered_photos: null      # their foreground photos: a folder (scripts/fetch_package_photos.sh), else video frames
