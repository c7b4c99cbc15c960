# Unlabelled Kinetics-style videos <root>/<split>/<class>/<video>; 4 gray frames at 6 fps, 256x256 (Sec. 4.4).
_target_: vidcolor.data.datamodule.KineticsClips
root: ${oc.env:VIDCOLOR_KINETICS,${paths.data_dir}/kinetics}
split: train
num_frames: 4             # reference_frames (3) + the target
fps: 6.0
size: 256                 # network input H = W; the ab targets are at size / 8
batch_size: 32
num_workers: 8
seed: ${seed}
