"""Everything a command prints or draws, one module per subject: common (shared figure and table
helpers), cte (curve, fit, export summary, hysteresis), optimize, continuum (verify), elbow_control,
wrist (the wrist analyses and workspace), wrist_control, sweep, calibration, and document (`report`:
the whole chain of a study as Markdown/HTML with figures). Pure functions returning text or bytes.

Layer 9 (report): imports the layers below it (errors ... sweep)."""
