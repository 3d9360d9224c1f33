"""Population-based optimisation shared by tuning and identification (``parapose.optimize``): the
evaluation of a population in process or on a Dask cluster (:mod:`.parallel`)."""
