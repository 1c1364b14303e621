# Laid over config.yaml: the ablation, its dt study and the ensembles at the coarse spacings only
# (1 mm; ensembles 1 and 0.8 mm), about a quarter of their cost, and the scheme studies without
# the 0.2 mm spacing (its ten runs of the consistent scheme cost more than the rest of the
# scheme study); everything else as config.yaml.
#   snakemake -j2 --configfile config.yaml config/ablation_reduced.yaml ablation ensemble
#   snakemake -j2 --configfile config.yaml config/ablation_reduced.yaml reference
ablation:
  spacings: [0.001]
  dt_study:
    spacings: [0.001]
ensemble:
  spacings: [0.001, 0.0008]
scheme_study_spacings: [0.0005, 0.0008, 0.001]
