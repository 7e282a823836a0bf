"""The study engine: resumable cases on local processes or Dask, safe folders, result and motion files."""
