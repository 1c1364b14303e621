# config.yaml with the ablation, dt study and ensemble reduced to the coarse spacings (1 mm;
# ensemble 1 and 0.8 mm): about a quarter of their cost.  The main study is unchanged.
#   snakemake -j2 -d runs-ablation --configfile config/ablation_reduced.yaml ablation ensemble
cases:
- poiseuille
- falling_film
angles:
- 2
- 5
- 7.5
- 10
- 15
spacings:
- 0.0002
- 0.0005
- 0.0008
- 0.001
physics:
  nu: 0.001
  rho: 1000.0
  g: 9.81
  L: 0.012
  periodic_length: 0.012
  normal_gravity_scale: 1.0
timing:
  poiseuille:
    t_end: 5.0
    t_compare: 5.0
    mean_window: 2.5
    output_interval: 0.01
  falling_film:
    t_end: 1.5
    t_compare: 1.5
    mean_window: 0.75
    output_interval: 0.01
scheme: {}
threads: 1
analysis:
  eta_points: 51
  delta_nu_bounds:
  - 0.02
  - 50.0
  y_position: mean
ablation:
  variants:
    paper_default: {}
    paper_clip:
      clip_negative_pressure: always
    paper_gradient:
      gradient: paper
    corrected:
      gradient: corrected
    mixed_source:
      source: mixed
    mixed_corrected:
      gradient: corrected
      source: mixed
    least_squares:
      laplacian: least_squares
    consistent_eq6:
      gradient: corrected
      source: mixed
      wall_velocity: mirror
      mixed_pnd_time: 0.01
    consistent:
      gradient: corrected
      source: mixed
      wall_velocity: mirror
      laplacian: least_squares
      mixed_pnd_time: 0.01
  normal_gravity_scales:
  - 0
  - 0.25
  - 0.5
  - 1
  cases:
  - poiseuille
  - falling_film
  angles:
  - 2
  - 5
  - 15
  spacings:
  - 0.001
  timing:
    poiseuille:
      t_end: 2.0
      t_compare: 2.0
      mean_window: 1.0
      output_interval: 0.01
    falling_film:
      t_end: 1.5
      t_compare: 1.5
      mean_window: 0.75
      output_interval: 0.01
  dt_study:
    variants:
    - paper_default
    - consistent
    dt_max:
    - 0.0002
    - 0.0001
    - 5.0e-05
    normal_gravity_scale: 1.0
    cases:
    - poiseuille
    - falling_film
    angles:
    - 2
    - 15
    spacings:
    - 0.001
ensemble:
  variants:
    paper_default: {}
  seeds:
  - 0
  - 1
  - 2
  - 3
  - 4
  perturbation: 0.01
  cases:
  - poiseuille
  - falling_film
  angles:
  - 2
  - 5
  spacings:
  - 0.001
  - 0.0008
  timing: {}
