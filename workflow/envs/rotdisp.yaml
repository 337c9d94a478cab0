# Software of every rule that runs rotdisp (`snakemake --sdm conda`). rotdisp itself is installed
# into the environment from this repository by rotdisp.post-deploy.sh (run once, after creation).
channels:
  - conda-forge
  - nodefaults
dependencies:
  - python >=3.11
  - pip
  - setuptools >=68
  - numpy >=1.26
  - numba >=0.60
  - scipy >=1.11
  - xarray >=2024.1
  - netcdf4 >=1.6
  - matplotlib-base >=3.8
  - tqdm >=4.66
  - pyyaml >=6
