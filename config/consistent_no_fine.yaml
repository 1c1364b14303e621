# As config/consistent.yaml without the 0.2 mm spacing (the expensive quarter of the study).
scheme: {gradient: corrected, source: mixed, wall_velocity: mirror, laplacian: least_squares, mixed_pnd_time: 0.01}
spacings: [0.0005, 0.0008, 0.001]
