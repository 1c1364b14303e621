# The paper's study with the scheme that does not damp (docs/damping.md): corrected gradient,
# mixed PPE source, mirrored wall velocity.  Run in its own directory:
#   snakemake -j2 -d runs-consistent --configfile config/consistent.yaml
scheme: {gradient: corrected, source: mixed, wall_velocity: mirror}
