# Smoke run: the coarsest spacing, two angles, 0.2 s.  Used by tests/workflow/test_pipeline_quick.py:
#   snakemake -j2 --configfile config/quick.yaml
cases: [poiseuille, falling_film]
angles: [5, 15]
spacings: [0.001]
physics:
  nu: 1.0e-3
  rho: 1000.0
  g: 9.81
  L: 0.012
  periodic_length: 0.012
  normal_gravity_scale: 1.0
timing:
  poiseuille:   {t_end: 0.2, t_compare: 0.2, mean_window: 0.1, output_interval: 0.02, t_spinup: 0.02}
  falling_film: {t_end: 0.2, t_compare: 0.2, mean_window: 0.1, output_interval: 0.02, t_spinup: 0.04}
scheme: {}
threads: 1
