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

# seconds; t_compare and t_spinup must be output times, mean_window ends at t_compare.  t_spinup
# is where the centreline (channel) / surface (film) is at about half its steady speed at L = 12 mm
timing:
  poiseuille:   {t_end: 5.0, t_compare: 5.0, mean_window: 2.5,  output_interval: 0.01, t_spinup: 0.01}
  falling_film: {t_end: 1.5, t_compare: 1.5, mean_window: 0.75, output_interval: 0.01, t_spinup: 0.04}

# mpsflow.scheme.Scheme options passed to every run as --set key=value (empty = package defaults),
# for example {gradient: paper}
scheme: {}

threads: 1                 # threads per simulation (numba)

analysis:
  eta_points: 51           # common y/L grid of the stacked profiles
  delta_nu_bounds: [0.02, 50.0]   # delta-nu fit search interval, multiples of nu
  y_position: mean         # compare at each layer's measured mean height (or: nominal)

# Scheme ablation: `snakemake -j2 ablation` -> results/ablation.nc, ablation_dt.nc,
# results/tables/ablation_*.csv, results/figures/ablation_*.png (docs/pipeline.md).
# Each variant's options are merged over `scheme`; an empty `variants` makes the target a no-op.
ablation:
  variants:
    paper_default: {}                                 # package defaults: gradient pmin, source pnd, clip where a free surface is
    paper_clip: {clip_negative_pressure: always}     # + negative pressures clipped in the closed channel too
    paper_gradient: {gradient: paper}                 # Eq. 5 as printed, P_j - P_i
    corrected: {gradient: corrected}
    mixed_source: {source: mixed}
    mixed_corrected: {gradient: corrected, source: mixed}
    least_squares: {laplacian: least_squares}        # the viscous Laplacian alone
    consistent_eq6: {gradient: corrected, source: mixed, wall_velocity: mirror, mixed_pnd_time: 0.01}
    consistent: {gradient: corrected, source: mixed, wall_velocity: mirror, laplacian: least_squares, mixed_pnd_time: 0.01}
  normal_gravity_scales: [0, 0.25, 0.5, 1]
  cases: [poiseuille, falling_film]
  angles: [2, 5, 15]
  spacings: [0.001, 0.0005]
  timing:                  # overrides `timing` for the ablation (keys left out: from `timing`)
    poiseuille:   {t_end: 2.0, t_compare: 2.0, mean_window: 1.0, output_interval: 0.01}
    falling_film: {t_end: 1.5, t_compare: 1.5, mean_window: 0.75, output_interval: 0.01}
  dt_study:                # time-step convergence: these variants at every dt_max -> results/ablation_dt.nc
    variants: [paper_default, consistent]
    dt_max: [2.0e-4, 1.0e-4, 5.0e-5]
    normal_gravity_scale: 1.0
    cases: [poiseuille, falling_film]
    angles: [2, 15]
    spacings: [0.0005]

# Seeded-perturbation ensembles: `snakemake -j2 ensemble` -> results/ensemble.nc,
# results/tables/ensemble.csv, results/figures/ensemble_*.png.  Timing: the main study's `timing`
# unless overridden here.  Every spacing of the study: the 20 runs at 0.2 mm are about 3/4 of the
# cost (about 30 min of both cores here; config/ablation_reduced.yaml keeps 1 and 0.8 mm).  Add the
# consistent scheme to `variants` to compare: consistent: {gradient: corrected, source: mixed,
# wall_velocity: mirror, laplacian: least_squares, mixed_pnd_time: 0.01}
ensemble:
  variants:
    paper_default: {}
  seeds: [0, 1, 2, 3, 4]
  perturbation: 0.01       # fraction of l0
  cases: [poiseuille, falling_film]
  angles: [2, 5]
  spacings: [0.001, 0.0008, 0.0005, 0.0002]
  timing: {}

# The paper's claims (results/tables/claims.csv, default target): the normal-gravity claims rest on
# the ablation runs of this variant at every ablation.normal_gravity_scales (ablation timing).
claims:
  normal_gravity: {variant: paper_default, cases: [poiseuille, falling_film], angles: [2], spacings: [0.001, 0.0005]}

# Ablation variants run on the main study's grid and timing: `snakemake -j2 schemes`
scheme_studies: [consistent]

# Sensitivity to the unstated L: `snakemake -j2 L_study` (ablation timing)
L_study:
  variants: [paper_default, consistent]
  L: [0.008, 0.012, 0.016]
  cases: [poiseuille, falling_film]
  angles: [2, 15]
  spacings: [0.001, 0.0005]

# Checkpoints (docs/reliability.md, "Killed runs resume"): every simulation writes its state
# beside its run file at the first output this many wall-clock seconds after the last checkpoint,
# and a job that was killed continues from it when Snakemake runs it again (`--resume`); the run
# file is bitwise the uninterrupted one's, and the checkpoints go when it is written.  Runs
# shorter than this write none.  0: off.
checkpoint_every_s: 60

# Particle pictures of the damping: `snakemake -j2 particles` -> one run per preset
# with particle snapshots, results/figures/particles_*.png, results/tables/particles_row_force.csv
# (docs/damping.md §5).  The main sweep, ablation and ensemble runs keep no snapshots.
particles:
  presets: [paper, consistent]   # `mpsflow simulate --preset`, side by side (`scheme` on top)
  case: poiseuille
  angle: 2
  spacing: 0.001
  t_end: 2.0
  output_interval: 0.01
  snapshot_interval: 0.01        # s, a multiple of output_interval
  times: [0.1, 0.5, 1.0, 2.0]    # snapshots drawn side by side
  rows: [1, 6]                   # fluid layers j (y = j l0) of the row-force history: next to the wall, centre
  force_window_start: 1.0        # the table averages the row force over t >= this (s)

# The flows beyond the paper (docs/cases.md): `snakemake -j2 validation` -> results/validation.nc,
# results/tables/validation_{case}.csv, results/figures/validation_{case}.png.  Not part of the
# default target.  Each case's block: its own parameters and its t_end / output_interval.
validation:
  cases: [couette, resting_layer, dam_break]
  presets: [paper, consistent]
  spacings: [0.0002, 0.0005, 0.0008, 0.001]
  couette:
    U: 0.01                  # m/s, the top plate (gap: physics.L)
    t_end: 0.5               # s; the slowest mode is below 1e-14 of U by then (steady)
    output_interval: 0.001   # s; the transient comparison is at 0.002, 0.005, 0.01, 0.02 s
  resting_layer:
    H: 0.012                 # m, the layer's depth
    t_end: 0.5
    output_interval: 0.01
  dam_break:                 # Koshizuka & Oka (1996): a = 0.146 m, a tank 4a wide
    a: 0.146                 # m, column width (height 2a)
    tank_width: 0.584
    tank_height: 0.438
    nu: 1.0e-6               # water (physics.nu is the paper's 1e-3)
    spacings: [0.0073, 0.00365]   # a/20, a/40
    t_end: 0.3               # s: T = t sqrt(2g/a) = 3.5, past the T <= 3 of the comparison
    output_interval: 0.005
    snapshot_interval: 0.1
    # the front is one particle of a splashing surge: each run once more at tighter PPE
    # tolerances, and the table gives each result's spread over the three (docs/cases.md)
    twins: [{ppe_rtol: 1.0e-9}, {ppe_rtol: 1.0e-10}]
    # Koshizuka's collision model: without it the paper scheme puts a particle through the
    # bottom wall at t = 0.21 s (a/20).  gradient pmin (the paper's) for the consistent preset
    # too: with its corrected gradient a particle of the thin front goes through the bottom
    # wall at t = 0.11 s (a/40) and 0.15 s (a/20), at a/20 also with source=pnd or
    # wall_velocity=zero; with gradient=pmin and its other options the run goes through.
    scheme: {collision: true, gradient: pmin}
