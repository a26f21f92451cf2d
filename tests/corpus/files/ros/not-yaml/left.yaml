image_width: [320
  camera_matrix: {{{
