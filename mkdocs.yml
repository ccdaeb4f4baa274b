# The documentation site: `pip install -e ".[docs]" && mkdocs build --strict` (docs/site.md).
site_name: invphys
site_description: Differentiable inverse-parameter estimation for surface energy-balance physics
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
exclude_docs: |
  _hooks.py
hooks:
  - docs/_hooks.py
plugins:
  - search
  - mkdocs-jupyter:
      execute: false
      include: ["notebooks/*.ipynb"]
      include_source: true
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: false
            merge_init_into_class: true
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.arithmatex:
      generic: true
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: info
nav:
  - Home: index.md
  - Run files: run-files.md
  - Physics: physics.md
  - Validation: validation.md
  - Reliability: reliability.md
  - Verdicts: verdicts.md
  - Outputs: outputs.md
  - Nomenclature: nomenclature.md
  - Architecture: architecture.md
  - Notebooks:
      - notebooks/surfrad_thermal_story.ipynb
      - notebooks/state_space_real_day.ipynb
      - notebooks/calibration_script.ipynb
      - notebooks/fusion.ipynb
      - notebooks/visible_body_colour_and_ward.ipynb
      - notebooks/colour_maps_from_images.ipynb
  - API guide:
      - Overview: api.md
      - Radiation and solar: api/radiation_solar.md
      - Thermal: api/thermal.md
      - Visible: api/visible.md
      - Least squares: api/fit_least_squares.md
      - Sampling: api/fit_sampling.md
      - Fusion: api/fusion.md
      - File formats: api/io.md
      - Pixels: api/pixels.md
  - API reference (from docstrings):
      - reference/io.md
      - reference/config.md
      - reference/build.md
      - reference/fit.md
      - reference/scene.md
      - reference/models.md
      - reference/report.md
  - Building this site: site.md
