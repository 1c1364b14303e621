# The solver check of the core issue: the paper's cases without gravity across the flow
# (normal_gravity_scale = 0), where the paper says the damping vanishes.  Run in its own
# directory so it does not mix with the main study:
#   snakemake -j2 -d runs-no-normal-gravity --configfile config/no_normal_gravity.yaml
cases: [poiseuille, falling_film]
angles: [2, 5, 15]
spacings: [0.0005, 0.001]
physics:
  normal_gravity_scale: 0.0
