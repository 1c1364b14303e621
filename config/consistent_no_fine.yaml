# As config/consistent.yaml without the 0.2 mm spacing (the expensive quarter of the study).
scheme: {gradient: corrected, source: mixed, wall_velocity: mirror}
spacings: [0.0005, 0.0008, 0.001]
