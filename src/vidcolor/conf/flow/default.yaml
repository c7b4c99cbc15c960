# The optical-flow baselines (method=flow): segments warped by dense flow, keypoints moved along it (baselines/).
method: farneback      # farneback | dis
threshold: 0.5         # segments: score above which a pixel takes the object
recursive: true        # segments: warp the previous frame's labels (false: frame 0's, with flow t -> 0)
