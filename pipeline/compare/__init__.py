"""Comparisons of planners: :mod:`.jobs` (what a job is, running jobs here or on a Dask
cluster) and :mod:`.report` (the rows, their CSV, the Markdown report and the plots)."""
