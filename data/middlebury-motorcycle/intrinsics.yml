%YAML:1.0
---
# Middlebury 2014 "Motorcycle", down-sampled by 4 (scikit-image's stereo_motorcycle):
# focal length 994.978 px, principal point (311.193, 254.877) px in the left image,
# the right image's principal point 31.086 px further right. Rectified: no distortion.
M1: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 994.978, 0., 311.193, 0., 994.978, 254.877, 0., 0., 1. ]
D1: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
M2: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 994.978, 0., 342.279, 0., 994.978, 254.877, 0., 0., 1. ]
D2: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
