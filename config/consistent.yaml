# The paper's study with the scheme that does not damp (docs/damping.md; the 'consistent'
# preset of mpsflow.scheme): corrected gradient, mixed PPE source with its PND term relaxed over
# 0.01 s, mirrored wall velocity, least-squares Laplacian.  Run in its own directory:
#   snakemake -j2 -d runs-consistent --configfile config/consistent.yaml
scheme: {gradient: corrected, source: mixed, wall_velocity: mirror, laplacian: least_squares, mixed_pnd_time: 0.01}
