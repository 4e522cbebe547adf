site_name: hand_design
site_description: Kinematic design of multi-fingered robot hands from potential dexterity
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy

nav:
  - Home: index.md
  - Method: method.md
  - Decisions: decisions.md
  - API reference:
      - api/index.md
      - Parameters and design sets: api/params.md
      - URDF and model: api/model.md
      - Joint grids, kinematics and engines: api/kinematics.md
      - Voxels and metrics: api/metrics.md
      - Any hand model: api/hands.md
      - Study: api/study.md
      - Design spaces and optimisers: api/optimise.md
      - Study outputs: api/outputs.md
      - Visualisation: api/viz.md
      - Command line: api/cli.md
      - Exceptions and file output: api/exceptions.md

markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: false
            heading_level: 2
            separate_signature: true
            show_signature_annotations: true
            merge_init_into_class: true
