"""The sweep engine: where a sweep's independent tasks run, and its labelled-array files.

* `engine` — one executor option for every sweep (serial, a local process pool, a local Dask
  cluster, or a Dask cluster by address), coarse chunks, results in task order, a progress
  bar, Dask's retries of a lost worker's chunks and resumable checkpoints;
* `checkpoint` — the chunks of a sweep already computed, kept on disk until it completes;
* `datasets` — sweep results as xarray Datasets in NetCDF-4 files (units, scenario attributes);
* `studies` — the studies beyond the seed's experiments (fine stability map, Monte Carlo
  miscalibration, gamma x stiffness, torque limit) computed on the engine and written as files.
"""
