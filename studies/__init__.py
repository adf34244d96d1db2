"""Studies at scale: many runs of a scenario with parameters varied, on Dask (docs/studies.md).

The package holds the shipped study files (``*.toml``) and the code that reads them
(:mod:`studies.spec`), runs them (:mod:`studies.run`) and reports them (:mod:`studies.report`).
"""
