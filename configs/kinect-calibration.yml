%YAML:1.0
---
# The paper's Kinect intrinsics, eq. (34): f k_u = f k_v = 620.7 px, (u_0, v_0) =
# (319.5, 239.5) px, 640x480. The paper gives no distortion, so it is zero here; a real
# camera's file comes from OpenCV's calibration (cv::calibrateCamera, or the
# `opencv_interactive-calibration` tool), which writes these same two keys.
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 620.7, 0., 319.5, 0., 620.7, 239.5, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
