# graindrag documentation: `pip install -e ".[docs]" && mkdocs build --strict` (or `mkdocs serve`).
# The strict build executes every tutorial (mkdocs-jupyter, allow_errors: false): a failing
# cell fails the build. Bed settling is cached in $GRAINDRAG_CACHE (default ~/.cache/graindrag).
site_name: graindrag
site_description: Rigid intruders dragged through 2D granular media (soft-sphere DEM)
docs_dir: docs
strict: true
exclude_docs: |
  hooks/
  gen_api.py

theme:
  name: material
  features:
    - navigation.sections
    - navigation.indexes
    - content.code.copy
    - search.suggest

hooks:
  - docs/hooks/graindrag_docs.py

plugins:
  - search
  - gen-files:
      scripts:
        - docs/gen_api.py
  - mkdocs-jupyter:
      include: ["tutorials/*.py"]
      execute: !ENV [GRAINDRAG_DOCS_EXECUTE, true]
      allow_errors: false
      cache: false
      include_source: true
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            show_submodules: false
            filters: ["!^_"]
            heading_level: 2
            show_signature_annotations: true
            separate_signature: true

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.details

extra_javascript:
  - https://unpkg.com/mathjax@3/es5/tex-mml-chtml.js

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The model: model.md
  - Materials, species and restitution: materials.md
  - Contact models beyond the paper's: contact-models.md
  - Runs and options: runs.md
  - The result file: result-file.md
  - Measurements and sign conventions: measurements.md
  - Stress and flow fields: fields.md
  - Movies: movies.md
  - Studies (one machine, a cluster): studies.md
  - Tutorials:
      - One run and its profiles: tutorials/01_one_run.py
      - A small sweep, fits and figures: tutorials/02_small_sweep.py
      - Reading and combining results with xarray: tutorials/03_xarray.py
      - A custom intruder outline: tutorials/04_custom_outline.py
      - "Extending: a new shape and a new motion mode": tutorials/05_extending.py
      - "A prescribed path: penetrate, then drag": tutorials/06_prescribed_path.py
  - "Extending: shapes and motion modes": extending.md
  - Time step: timestep.md
  - Resistive force theory:
      - Resistive force theory: rft.md
      - RFT at the quick scale: rft/quick.md
      - RFT tables: rft/tables.md
  - Dynamics: dynamics.md
  - "Prescribed motion, wheels, wall forces": motion.md
  - "Wheels: drawbar, torque and sinkage against slip": wheels.md
  - Several bodies: bodies.md
  - Reproduction record: reproduction.md
  - Performance:
      - Performance: performance.md
      - The frozen far field: performance/far-field.md
      - GPU backend (experimental): performance/gpu.md
      - Comparison with LAMMPS: vs_lammps.md
      - "LAMMPS: every mismatch": vs_lammps_mismatches.md
  - API reference: reference/index.md
