# mpsflow study configuration: the paper's sweep (Motezuki & Cheng, §3-4).
# Validated against workflow/schemas/config.schema.yaml before any job; keys in docs/pipeline.md.
cases: [poiseuille, falling_film]
angles: [2, 5, 7.5, 10, 15]               # degrees (Table 1)
spacings: [0.0002, 0.0005, 0.0008, 0.001] # l0 (m); each must divide L and periodic_length

physics:
  nu: 1.0e-3               # m2/s (paper §3)
  rho: 1000.0              # kg/m3
  g: 9.81                  # m/s2
  L: 0.012                 # channel width / film thickness (m); 12 mm = multiple of all spacings
  periodic_length: 0.012   # periodic box length in x (m)
  normal_gravity_scale: 1.0

timing:                    # seconds; t_compare must be an output time, mean_window ends there
  poiseuille:   {t_end: 5.0, t_compare: 5.0, mean_window: 2.5,  output_interval: 0.01}
  falling_film: {t_end: 1.5, t_compare: 1.5, mean_window: 0.75, output_interval: 0.01}

# mpsflow.scheme.Scheme options passed to every run as --set key=value (empty = package defaults),
# for example {gradient: paper}
scheme: {}

threads: 1                 # threads per simulation (numba)

analysis:
  eta_points: 51           # common y/L grid of the stacked profiles
  delta_nu_bounds: [0.02, 50.0]   # delta-nu fit search interval, multiples of nu
  y_position: mean         # compare at each layer's measured mean height (or: nominal)

# Scheme ablation (issue 6): `snakemake -j2 ablation` -> results/ablation.nc.
# Each variant's options are merged over `scheme`; an empty `variants` makes the target a no-op.
ablation:
  variants: {}
  normal_gravity_scales: [0, 0.25, 0.5, 1]
  cases: [poiseuille, falling_film]
  angles: [2, 5, 15]
  spacings: [0.001, 0.0005]
