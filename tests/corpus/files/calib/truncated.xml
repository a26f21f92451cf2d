<?xml version="1.0"?>
<opencv_storage>
<format_version>1</format_version>
<generator>stereorig</generator>
<created>"synthetic truth"</created>
<image_width>320</image_width>
<image_height>240</image_height>
<M1 type_id="opencv-matrix">
  <rows>3</rows>
  <cols>3</cols>
  <dt>d</dt>
  <data>
    310.39999999999998 0. 161.59999999999999 0. 310.39999999999998 118.8
    0. 0. 1.</data></M1>
<D1 type_id="opencv-matrix">
  <rows>1</rows>
  <cols>5</cols>
  <dt>d</dt>
  <data>
    -0.11 0.080000000000000002 0.00059999999999999995
    -0.00040000000000000002 0.</data></D1>
<M2 type_id="opencv-matrix">
  <rows>3</rows>
  <cols>3</cols>
  <dt>d</dt>
  <data>
    311.64159999999998 0. 158.94999999999999 0. 311.64159999999998
    120.84999999999999 0. 0. 1.</data></M2>
<D2 type_id="opencv-matrix">
  <rows>1</rows>
  <cols>5</cols>
  <dt>d</dt>
  <data>
    -0.095000000000000001 0.059999999999999998