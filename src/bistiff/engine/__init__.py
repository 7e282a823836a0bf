"""The study engine: resumable cases on local processes or Dask, safe output folders, atomic files, provenance."""
