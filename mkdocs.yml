site_name: ctedesign
site_description: Design, simulate and verify compliant torsion elements (CTE) for variable-stiffness joints
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - toc.follow

extra_css:
  - stylesheets/extra.css

hooks:
  - tools/mkdocs_hooks.py

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.betterem:       # N*mm is a unit, not emphasis
      smart_enable: all
  - pymdownx.superfences
  - pymdownx.details
  - pymdownx.snippets:
      base_path: [docs/examples, studies]   # command outputs; the shipped study files
      check_paths: true
  - mkdocs-click

validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn

nav:
  - Home: index.md
  - Tutorial: tutorial.md
  - How-to:
      - Sweeps on a laptop and on a Dask cluster: howto/sweeps.md
      - Calibrate from rig data: howto/calibrate.md
      - The wrist: howto/wrist.md
  - Guide:
      - Curve, fit and validate: guide/curve-validate.md
      - Optimise: guide/optimize.md
      - Export: guide/export.md
      - The continuum check (verify): guide/verify.md
      - Hysteresis and the elbow controllers: guide/control.md
      - Report: guide/report.md
      - The printable TPU spring: guide/printable-spring.md
  - Reference:
      - Commands: reference/commands/index.md
      - Study files: reference/study.md
      - Exit codes: reference/exit-codes.md
      - Conventions and input bounds: reference/conventions.md
  - The model and its evidence: model.md
  - Benchmarks: benchmarks.md
  - Papers: papers.md
  - Code layout: layout.md
