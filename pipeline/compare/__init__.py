"""Comparisons of planners: :mod:`.jobs` (what a job is, running jobs here or on a Dask
cluster), :mod:`.report` (the rows, their CSV, summaries and the Markdown report, and the
files) and :mod:`.plots` (the report's plots)."""
