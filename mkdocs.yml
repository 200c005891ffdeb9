site_name: smcpin
site_description: >-
  Robust tracking control of robot manipulators on Pinocchio: sliding mode control with
  disturbance observers, compensated inverse dynamics and computed torque on any URDF arm.
docs_dir: docs
# the hooks and the Griffe extension are Python beside the pages, not pages
exclude_docs: |
  *.py
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      toggle: {icon: material/weather-night, name: Dark mode}
    - scheme: slate
      toggle: {icon: material/weather-sunny, name: Light mode}

hooks:
  - docs/hooks.py

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.arithmatex:  # marks the equations; docs/hooks.py writes them as MathML
      generic: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.details

plugins:
  - search
  - autorefs
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            extensions:
              - docs/griffe_smcpin.py
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_symbol_type_heading: true
            show_symbol_type_toc: true
            show_signature_annotations: true
            separate_signature: true
            signature_crossrefs: true
            members_order: source
            merge_init_into_class: true
            filters: ["!^_"]
            show_if_no_docstring: true
            heading_level: 1

nav:
  - Home: index.md
  - Installation and the command line: install.md
  - Command-line reference: cli.md
  - The papers:
      - Lee (1991): lee1991.md
      - Ferrara & Magnani (2007): ferrara2007.md
      - Jezernik, Curk & Harnik (1994): jezernik1994.md
  - Using it:
      - Gains by design: design.md
      - Seeing a run: viewing.md
      - Robustness sweeps: sweeps.md
      - Every law on every arm: matrix.md
      - Robots: robots.md
      - References: references.md
      - Controllers: controllers.md
      - Writing a law: writing-a-law.md
  - How it works:
      - How it is put together: architecture.md
      - Limits, files and platform: limits.md
      - Speed: speed.md
  - API reference:
      - smcpin: api/index.md
      - Simulation:
          - smcpin.simulate: api/simulate.md
          - smcpin.result: api/result.md
          - smcpin.certificate: api/certificate.md
          - smcpin.plant: api/plant.md
          - smcpin.nominal: api/nominal.md
          - smcpin.columns: api/columns.md
      - Arms and uncertainty:
          - smcpin.robots: api/robots.md
          - smcpin.chain: api/chain.md
          - smcpin.random_arms: api/random_arms.md
          - smcpin.uncertainty: api/uncertainty.md
          - smcpin.bounds: api/bounds.md
          - smcpin.actuators: api/actuators.md
          - smcpin.loads: api/loads.md
          - smcpin.friction: api/friction.md
      - References and outputs:
          - smcpin.references: api/references.md
          - smcpin.outputs: api/outputs.md
      - Laws:
          - smcpin.controllers: api/controllers.md
          - smcpin.controllers.base: api/controllers.base.md
          - smcpin.controllers.design: api/controllers.design.md
          - smcpin.controllers.lee_smc: api/controllers.lee_smc.md
          - smcpin.controllers.ferrara: api/controllers.ferrara.md
          - smcpin.controllers.jezernik: api/controllers.jezernik.md
          - smcpin.controllers.computed_torque: api/controllers.computed_torque.md
      - Studies:
          - smcpin.experiments: api/experiments.md
          - smcpin.sweep: api/sweep.md
          - smcpin.matrix: api/matrix.md
          - smcpin.bench: api/bench.md
          - smcpin.peers: api/peers.md
          - smcpin.metrics: api/metrics.md
      - Seeing and files:
          - smcpin.viewer: api/viewer.md
          - smcpin.plotting: api/plotting.md
          - smcpin.textures: api/textures.md
          - smcpin.cli: api/cli.md
          - smcpin.errors: api/errors.md
          - smcpin.limits: api/limits.md
