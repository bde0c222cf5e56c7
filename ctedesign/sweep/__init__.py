"""Parameter sweeps of a CTE study: every point simulated, fitted and checked, results in SQLite.

  points   the points of the study's [sweep] table (grid, Sobol or Latin hypercube, seeded) and the
           result row of one point (evaluate_point, which never raises for a bad design)
  store    DIR/sweep.sqlite and its lock: one committed row per finished point, exact resume
  runners  run_sweep in this process, in local worker processes or on a dask.distributed cluster
  results  the stored rows for reports, the best points, the Pareto front, a point's study

Layer 8 (sweep): imports the layers below it (errors ... optimize)."""
