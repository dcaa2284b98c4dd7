site_name: designer
site_description: From a symbolic NTSM+UDE design spec to checked, generated and verified fixed-step C and Python
docs_dir: docs
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The spec: spec.md
  - The checks: checks.md
  - The laws: laws.md
  - C integration: c-integration.md
  - Analysis: analysis.md
  - Simulation and sweeps: simulation.md
  - The sensing path: sensing.md
  - Calibration and sensitivity: fit.md
  - Tuning: tuning.md
  - Validation evidence: validation.md
  - Robustness: robustness.md
  - Python API: api.md
  - Tutorial notebook (download): tutorial.ipynb
  - The paper: paper.md
  - Integration contract: contract.md

markdown_extensions:
  - toc:
      permalink: true
  - tables
  - admonition
  - attr_list
  - md_in_html
  - pymdownx.details
  - pymdownx.highlight
  - pymdownx.superfences

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            # the docstrings' Sphinx roles (:func:`load`) as cross-references (docs/hooks/griffe_roles.py)
            extensions:
              - docs/hooks/griffe_roles.py:SphinxRoles
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_submodules: false
            members_order: source
            filters: ["!^_"]

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
