"""Study files: TOML -> validated dataclasses. cte (the CTE study: spring, [requirements],
[elbow], [analysis], [export]...), wrist (the wrist study), optimize_settings and sweep_settings
(the [optimize] and [sweep] tables of both).

Layer 5 (study): imports everything below it (errors ... elbow, wrist, continuum: the root zones a
study with continuum roots asks for), nothing that runs a study."""
