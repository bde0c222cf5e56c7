"""Parameter sweeps of a CTE study (core): the points of its [sweep] table, the local and Dask
runners, the SQLite store with exact resume, the Pareto front.

Layer 8 (sweep): imports the layers below it (errors ... optimize)."""
