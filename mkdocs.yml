site_name: bistiff
site_description: Hybrid models, simulation and optimal control of robots with clutched elastic joints
docs_dir: docs
site_dir: build/site
strict: true
nav:
  - Home: index.md
  - Where each result is: outputs.md
  - Experiment files: experiment-files.md
  - Optimal control: ocp.md
  - Mode-sequence discovery: discovery.md
  - Design: design.md
  - Closed loop: control.md
  - Identification: identify.md
  - MuJoCo, the second opinion: mujoco.md
  - Spatial arms, the Panda: spatial.md
  - Results against the paper: results.md
  - Benchmarks: benchmarks.md
  - Testing: testing.md
  - API reference:
      - Parameters and systems: api/systems.md
      - Optimal control: api/ocp.md
      - Simulation: api/simulate.md
      - MuJoCo: api/mujoco.md
      - Analysis and figures: api/analysis.md
      - Experiments: api/experiments.md
      - The paper: api/paper.md
      - Identification: api/identify.md
      - Errors, files, processes, the CLI: api/errors.md
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
markdown_extensions:
  - tables
  - toc:
      permalink: true
