# Laid over config.yaml: a reference set that fits about an hour of a busy 2-core machine.  The
# main study and the claims as config.yaml; the ablation with three variants (the default, the
# channel clipped as MPS-Basic does, the consistent preset) at three normal-gravity scales, 2 and
# 15 deg, 1 mm; its dt study and the L study at 1 mm; the ensembles with three seeds at 1 mm; the
# consistent scheme's study without 0.2 mm.
#   snakemake -j2 --configfile config.yaml config/reference_reduced.yaml reference
ablation:
  run: [paper_default, paper_clip, consistent]
  normal_gravity_scales: [0, 0.5, 1]
  angles: [2, 15]
  spacings: [0.001]
  dt_study:
    spacings: [0.001]
ensemble:
  seeds: [0, 1, 2]
  spacings: [0.001]
L_study:
  spacings: [0.001]
scheme_study_spacings: [0.0005, 0.0008, 0.001]
