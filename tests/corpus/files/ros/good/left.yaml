image_width: 320
image_height: 240
camera_name: stereorig_left
camera_matrix:
  rows: 3
  cols: 3
  data: [310.4, 0.0, 161.6, 0.0, 310.4, 118.8, 0.0, 0.0, 1.0]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.11, 0.08, 0.0006, -0.0004, 0.0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
projection_matrix:
  rows: 3
  cols: 4
  data: [310.1111743461372, 0.0, 160.33920288085938, 0.0, 0.0, 310.1111743461372,
    119.87491035461426, 0.0, 0.0, 0.0, 1.0, 0.0]
