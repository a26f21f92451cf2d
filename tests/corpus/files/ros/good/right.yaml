image_width: 320
image_height: 240
camera_name: stereorig_right
camera_matrix:
  rows: 3
  cols: 3
  data: [311.6416, 0.0, 158.95, 0.0, 311.6416, 120.85, 0.0, 0.0, 1.0]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.095, 0.06, -0.0003, 0.0005, 0.0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
projection_matrix:
  rows: 3
  cols: 4
  data: [310.1111743461372, 0.0, 160.33920288085938, -24.808893947690976, 0.0, 310.1111743461372,
    119.87491035461426, 0.0, 0.0, 0.0, 1.0, 0.0]
