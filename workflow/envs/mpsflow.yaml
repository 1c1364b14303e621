# Software of every rule (used with `snakemake --sdm conda`; the default run uses the
# environment of the README's set-up, where mpsflow is pip-installed).
channels:
  - conda-forge
  - nodefaults
dependencies:
  - python=3.11
  - numpy>=1.26
  - scipy>=1.11
  - numba>=0.59
  - llvmlite
  - pyamg>=5.0
  - threadpoolctl>=3.1
  - xarray>=2024.1
  - netcdf4>=1.6
  - pandas>=2.0
  - matplotlib>=3.8
  - pyyaml>=6
  - jsonschema>=4
  - meshio>=5.3
  - pillow>=10
  - pip
  - pip:
      - -e ../..
