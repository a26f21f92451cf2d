%YAML 1.2
---
format_version: 1
generator: stereorig
created: synthetic truth
image_width: 320
image_height: 240
M1: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 310.39999999999998, 0., 161.59999999999999, 0.,
       310.39999999999998, 118.8, 0., 0., 1. ]
D1: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -0.11, 0.080000000000000002, 0.00059999999999999995,
       -1.154e+18, 0. ]
M2: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 311.64159999999998, 0., 158.94999999999999, 0.,
       311.64159999999998, 120.84999999999999, 0., 0., 1. ]
D2: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -0.095000000000000001, 0.059999999999999998,
       -0.00029999999999999997, 0.00050000000000000001, 0. ]
R: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]
T: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ -80., 0., 0. ]
E: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 0., 0., 0., 0., 0., 80., 0., -80., 0. ]
F: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 0., 0., 0., 0., 0., -0.63500127000254769, 0.,
       0.63754127508255787, 1. ]
R1: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]
R2: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]
P1: !!opencv-matrix
   rows: 3
   cols: 4
   dt: d
   data: [ 310.1111743461372, 0., 160.33920288085938, 0., 0.,
       310.1111743461372, 119.87491035461426, 0., 0., 0., 1., 0. ]
P2: !!opencv-matrix
   rows: 3
   cols: 4
   dt: d
   data: [ 310.1111743461372, 0., 160.33920288085938,
       -24808.893947690976, 0., 310.1111743461372, 119.87491035461426,
       0., 0., 0., 1., 0. ]
Q: !!opencv-matrix
   rows: 4
   cols: 4
   dt: d
   data: [ 1., 0., 0., -160.33920288085938, 0., 1., 0.,
       -119.87491035461426, 0., 0., 0., 310.1111743461372, 0., 0.,
       0.012500000000000001, 0. ]
rms: 0.
square_size: -1.
units: mm
board: ""
alpha: 0.
roi1: !!opencv-matrix
   rows: 1
   cols: 4
   dt: i
   data: [ 0, 0, 320, 240 ]
roi2: !!opencv-matrix
   rows: 1
   cols: 4
   dt: i
   data: [ 0, 0, 320, 239 ]
options:
   {}
