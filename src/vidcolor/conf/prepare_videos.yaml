# vidcolor prepare-videos src=<root> out=<root2> [short_side=256] [fps=null] [gop=6] [workers=null]
#   Re-encode a Kinetics-style tree <src>/<split>/<class>/<video> for training: H.264 with the short side at
#   short_side px (never upscaled), a keyframe every gop frames, the frame rate kept (or fps=), audio dropped, into
#   the same layout under out (train with data.root=<out>). Resumable: videos already there are skipped, an
#   interrupted one leaves nothing under its final name. Bad files are counted and listed (<out>/prepare.json).
defaults:
  - paths: default
  - hydra: default
  - _self_

src: ???
out: ???
short_side: 256
fps: null                # null: keep each video's frame rate
gop: 6                   # frames between keyframes at most (a 4-frame 6 fps clip at 24-30 fps spans 12-15 frames)
crf: 20                  # libx264 quality
preset: veryfast         # libx264 speed preset
tune: fastdecode         # libx264 tune (null: none); fastdecode: no CABAC / deblocking, decodes faster
folder_fps: 30.0         # the rate of frame-folder videos
workers: null            # processes (null: every core)
progress: true
