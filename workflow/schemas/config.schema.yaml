$schema: "https://json-schema.org/draft/2020-12/schema"
description: >
  mpsflow study configuration (config.yaml). Every key is documented in docs/pipeline.md.
  Unknown keys are rejected; missing keys take the defaults below.
type: object
additionalProperties: false
properties:
  cases:
    description: benchmark cases to run
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: string, enum: [poiseuille, falling_film]}
    default: [poiseuille, falling_film]
  angles:
    description: inclination angles (degrees), 0 < angle < 90
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 90}
    default: [2, 5, 7.5, 10, 15]
  spacings:
    description: initial particle distances l0 (m); each must divide L and periodic_length
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: number, exclusiveMinimum: 0, maximum: 0.01}
    default: [0.0002, 0.0005, 0.0008, 0.001]
  physics:
    description: physical parameters shared by every run
    type: object
    additionalProperties: false
    default: {}
    properties:
      nu: {description: kinematic viscosity (m2/s), type: number, exclusiveMinimum: 0, default: 1.0e-3}
      rho: {description: density (kg/m3), type: number, exclusiveMinimum: 0, default: 1000.0}
      g: {description: gravity (m/s2), type: number, minimum: 0, default: 9.81}
      L: {description: channel width / film thickness (m), type: number, exclusiveMinimum: 0, default: 0.012}
      periodic_length: {description: periodic box length in x (m), type: number, exclusiveMinimum: 0, default: 0.012}
      normal_gravity_scale: {description: factor on the gravity component normal to the flow, type: number, minimum: 0, default: 1.0}
  timing:
    description: per-case end time, comparison time, averaging window and output interval (s)
    type: object
    additionalProperties: false
    default: {}
    properties:
      poiseuille:
        $ref: "#/$defs/timing"
        default: {t_end: 5.0, t_compare: 5.0, mean_window: 2.5, output_interval: 0.01, t_spinup: 0.01}
      falling_film:
        $ref: "#/$defs/timing"
        default: {t_end: 1.5, t_compare: 1.5, mean_window: 0.75, output_interval: 0.01, t_spinup: 0.04}
  scheme:
    description: >
      options of mpsflow.scheme.Scheme passed to every run as --set key=value (empty = the
      package defaults); validated by Scheme.from_dict before any job starts
    type: object
    default: {}
    additionalProperties:
      type: [string, number, boolean]
  threads:
    description: threads per simulation (handed to numba)
    type: integer
    minimum: 1
    default: 1
  analysis:
    description: options of mpsflow.analysis.analyse_run
    type: object
    additionalProperties: false
    default: {}
    properties:
      eta_points: {description: points of the common y/L grid, type: integer, minimum: 3, default: 51}
      delta_nu_bounds:
        description: search interval of the delta-nu fit, as multiples of nu (lo < 1 < hi)
        type: array
        items: {type: number, exclusiveMinimum: 0}
        minItems: 2
        maxItems: 2
        default: [0.02, 50.0]
      y_position:
        description: compare at each layer's measured mean height (mean) or at j*l0 (nominal)
        type: string
        enum: [mean, nominal]
        default: mean
  ablation:
    description: >
      scheme-variant ablation, target `snakemake -j2 ablation`: every variant x
      normal_gravity_scale x case x angle x spacing, written to results/ablation.nc
    type: object
    additionalProperties: false
    default: {}
    properties:
      variants:
        description: name -> Scheme options (merged over the top-level scheme block)
        type: object
        default: {}
        propertyNames: {pattern: "^[A-Za-z0-9_]+$"}
        additionalProperties:
          type: object
          additionalProperties: {type: [string, number, boolean]}
      run:
        description: names of `variants` the ablation runs (empty = every variant)
        type: array
        items: {type: string, pattern: "^[A-Za-z0-9_]+$"}
        uniqueItems: true
        default: []
      normal_gravity_scales:
        type: array
        items: {type: number, minimum: 0}
        uniqueItems: true
        default: [0, 0.25, 0.5, 1]
      cases:
        type: array
        items: {type: string, enum: [poiseuille, falling_film]}
        uniqueItems: true
        default: [poiseuille, falling_film]
      angles:
        type: array
        items: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 90}
        uniqueItems: true
        default: [2, 5, 15]
      spacings:
        type: array
        items: {type: number, exclusiveMinimum: 0, maximum: 0.01}
        uniqueItems: true
        default: [0.001, 0.0005]
      timing:
        description: >
          per-case override of the top-level timing block for the ablation runs (and the
          dt study); keys left out are taken from timing.{case}
        $ref: "#/$defs/timing_override"
        default: {}
      dt_study:
        description: >
          time-step convergence set of the ablation target: the named ablation variants run
          with dt_max in `dt_max`, written to results/ablation_dt.nc (empty variants = off)
        type: object
        additionalProperties: false
        default: {}
        properties:
          variants:
            description: names of ablation.variants to run at every dt_max
            type: array
            items: {type: string, pattern: "^[A-Za-z0-9_]+$"}
            uniqueItems: true
            default: []
          dt_max:
            description: values of the Scheme option dt_max (s)
            type: array
            items: {type: number, exclusiveMinimum: 0}
            uniqueItems: true
            default: [2.0e-4, 1.0e-4, 5.0e-5]
          normal_gravity_scale: {type: number, minimum: 0, default: 1.0}
          cases:
            type: array
            items: {type: string, enum: [poiseuille, falling_film]}
            uniqueItems: true
            default: [poiseuille, falling_film]
          angles:
            type: array
            items: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 90}
            uniqueItems: true
            default: [2, 15]
          spacings:
            type: array
            items: {type: number, exclusiveMinimum: 0, maximum: 0.01}
            uniqueItems: true
            default: [0.0005]
  ensemble:
    description: >
      seeded-perturbation ensembles, target `snakemake -j2 ensemble`: every
      variant x case x angle x spacing x seed with the initial lattice displaced randomly by
      `perturbation` l0, written to results/ensemble.nc (mean, spread and the sign verdict)
    type: object
    additionalProperties: false
    default: {}
    properties:
      variants:
        description: name -> Scheme options (merged over the top-level scheme block); {} = off
        type: object
        default: {}
        propertyNames: {pattern: "^[A-Za-z0-9_]+$"}
        additionalProperties:
          type: object
          additionalProperties: {type: [string, number, boolean]}
      seeds:
        description: seeds of the initial displacement (RunParams seed)
        type: array
        items: {type: integer, minimum: 0}
        uniqueItems: true
        minItems: 1
        default: [0, 1, 2, 3, 4]
      perturbation:
        description: initial random displacement as a fraction of l0 (RunParams perturbation)
        type: number
        minimum: 0
        maximum: 0.25
        default: 0.01
      cases:
        type: array
        items: {type: string, enum: [poiseuille, falling_film]}
        uniqueItems: true
        default: [poiseuille, falling_film]
      angles:
        type: array
        items: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 90}
        uniqueItems: true
        default: [2, 5]
      spacings:
        type: array
        items: {type: number, exclusiveMinimum: 0, maximum: 0.01}
        uniqueItems: true
        default: [0.001, 0.0008, 0.0005, 0.0002]
      timing:
        description: per-case override of the top-level timing block for the ensemble runs
        $ref: "#/$defs/timing_override"
        default: {}
  claims:
    description: >
      the paper's claims (mpsflow.claims), results/tables/claims.csv in the default target; the
      normal-gravity claims rest on the ablation runs of `normal_gravity.variant` at every
      ablation.normal_gravity_scales, at these angles and spacings (ablation timing)
    type: object
    additionalProperties: false
    default: {}
    properties:
      normal_gravity:
        type: object
        additionalProperties: false
        default: {}
        properties:
          variant: {description: "name of an ablation.variants entry (the paper's scheme)", type: string, default: paper_default}
          cases:
            type: array
            items: {type: string, enum: [poiseuille, falling_film]}
            uniqueItems: true
            default: [poiseuille, falling_film]
          angles:
            type: array
            items: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 90}
            uniqueItems: true
            minItems: 1
            default: [2]
          spacings:
            type: array
            items: {type: number, exclusiveMinimum: 0, maximum: 0.01}
            uniqueItems: true
            minItems: 1
            default: [0.001, 0.0005]
  scheme_studies:
    description: >
      names of ablation.variants run on the main study's grid (cases x angles x spacings) and
      timing, target `snakemake -j2 schemes`: results/schemes/{name}/summary.nc,
      results/tables/schemes/{name}/*.csv with their claims
    type: array
    items: {type: string, pattern: "^[A-Za-z0-9_]+$"}
    uniqueItems: true
    default: []
  scheme_study_spacings:
    description: spacings of the scheme studies (empty = the main study's `spacings`)
    type: array
    items: {type: number, exclusiveMinimum: 0, maximum: 0.01}
    uniqueItems: true
    default: []
  L_study:
    description: >
      sensitivity to the unstated channel width / film thickness L, target `snakemake -j2
      L_study`: the named ablation variants at every L (ablation timing), results/L_study.nc
    type: object
    additionalProperties: false
    default: {}
    properties:
      variants:
        type: array
        items: {type: string, pattern: "^[A-Za-z0-9_]+$"}
        uniqueItems: true
        default: []
      L:
        description: values of physics.L (m); each a multiple of every spacing of the block
        type: array
        items: {type: number, exclusiveMinimum: 0}
        uniqueItems: true
        default: [0.008, 0.012, 0.016]
      cases:
        type: array
        items: {type: string, enum: [poiseuille, falling_film]}
        uniqueItems: true
        default: [poiseuille, falling_film]
      angles:
        type: array
        items: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 90}
        uniqueItems: true
        default: [2, 15]
      spacings:
        type: array
        items: {type: number, exclusiveMinimum: 0, maximum: 0.01}
        uniqueItems: true
        default: [0.001, 0.0005]
  checkpoint_every_s:
    description: >
      wall-clock seconds between a simulation's checkpoints (mpsflow simulate
      --checkpoint-every-s; the rules pass --resume, so a killed job continues from its last
      one); 0 = off
    type: number
    minimum: 0
    default: 60
  particles:
    description: >
      particle pictures of the damping , target `snakemake -j2 particles`: one run
      per scheme preset with particle snapshots, drawn side by side (docs/damping.md §5)
    type: object
    additionalProperties: false
    default: {}
    properties:
      presets:
        description: scheme presets (mpsflow simulate --preset), one run each
        type: array
        items: {type: string, enum: [paper, consistent]}
        uniqueItems: true
        minItems: 1
        default: [paper, consistent]
      case: {type: string, enum: [poiseuille, falling_film], default: poiseuille}
      angle: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 90, default: 2}
      spacing: {type: number, exclusiveMinimum: 0, maximum: 0.01, default: 0.001}
      t_end: {description: simulated time (s), type: number, exclusiveMinimum: 0, default: 2.0}
      output_interval: {description: profile interval (s), type: number, exclusiveMinimum: 0, default: 0.01}
      snapshot_interval:
        description: particle snapshot interval (s), a multiple of output_interval
        type: number
        exclusiveMinimum: 0
        default: 0.01
      times:
        description: snapshot times drawn in the particle figures (s)
        type: array
        items: {type: number, exclusiveMinimum: 0}
        minItems: 1
        default: [0.1, 0.5, 1.0, 2.0]
      rows:
        description: fluid layers j (y = j l0) of the row-force history
        type: array
        items: {type: integer, minimum: 1}
        minItems: 1
        default: [1, 6]
      force_window_start:
        description: start of the window over which the row-force table averages (s)
        type: number
        minimum: 0
        default: 1.0
  validation:
    description: >
      the flows beyond the paper, target `snakemake -j2 validation` (docs/cases.md): each case
      of `cases` at every preset x spacing; a case's block holds its own parameters (couette: U;
      resting_layer: H) and t_end / output_interval, checked by the case before any job
    type: object
    default: {}
    properties:
      cases:
        description: >
          validation flows to run (mpsflow.cases.validation_names); dam_break needs its own
          block (spacings that divide its lengths, water's nu), as config.yaml has
        type: array
        items: {type: string, enum: [couette, resting_layer, dam_break]}
        uniqueItems: true
        default: [couette, resting_layer]
      presets:
        description: scheme presets (mpsflow simulate --preset), one run each
        type: array
        items: {type: string, enum: [paper, consistent]}
        uniqueItems: true
        minItems: 1
        default: [paper, consistent]
      spacings:
        description: initial particle distances l0 (m); each must divide the case's lengths
        type: array
        items: {type: number, exclusiveMinimum: 0, maximum: 0.01}
        uniqueItems: true
        minItems: 1
        default: [0.0002, 0.0005, 0.0008, 0.001]
    additionalProperties:
      description: >
        one case's block: its parameters, t_end, output_interval, and optionally nu / rho / g
        over physics, its own spacings, a snapshot_interval, scheme options and twins (checked
        by the case)
      type: object
      properties:
        twins:
          description: >
            Scheme options laid over the runs' own, one more run of every preset and spacing
            each (e.g. a tighter ppe_rtol); the validation table gives each result's spread
            over a run and its twins
          type: array
          items: {type: object, minProperties: 1}
      additionalProperties:
        type: [number, array, object]
        items: {type: number, exclusiveMinimum: 0}
$defs:
  timing:
    type: object
    additionalProperties: false
    required: [t_end, t_compare, mean_window, output_interval]
    properties:
      t_end: {description: simulated time (s), type: number, exclusiveMinimum: 0}
      t_compare: {description: comparison time (s), must be an output time <= t_end, type: number, exclusiveMinimum: 0}
      mean_window: {description: averaging window ending at t_compare (s), type: number, minimum: 0}
      output_interval: {description: profile recording interval (s), type: number, exclusiveMinimum: 0}
      t_spinup: {description: "time of the spin-up comparison (s), an output time <= t_end; left out: no spin-up comparison", type: number, exclusiveMinimum: 0}
  timing_override:
    type: object
    additionalProperties: false
    properties:
      poiseuille: {$ref: "#/$defs/timing_partial"}
      falling_film: {$ref: "#/$defs/timing_partial"}
  timing_partial:
    type: object
    additionalProperties: false
    properties:
      t_end: {type: number, exclusiveMinimum: 0}
      t_compare: {type: number, exclusiveMinimum: 0}
      mean_window: {type: number, minimum: 0}
      output_interval: {type: number, exclusiveMinimum: 0}
      t_spinup: {type: number, exclusiveMinimum: 0}
