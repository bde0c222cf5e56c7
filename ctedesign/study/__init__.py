"""Study files: TOML -> validated dataclasses. reading (a study file's TOML within its bounds, the
checked values of its keys), tables (each table of a CTE study: [cte], [material], [analysis],
[export], [requirements], [elbow]...), cte (the CTE study: the Study object, loading, its [optimize]
and [sweep] tables, writing it back), wrist (the wrist study), optimize_settings and sweep_settings
(the [optimize] and [sweep] settings of both).

Layer 5 (study): imports everything below it (errors ... elbow, wrist, continuum: the root zones a
study with continuum roots asks for), nothing that runs a study."""
