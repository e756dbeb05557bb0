site_name: bmo3d
site_description: A 3-D swarm simulator for Butterfly Mating Optimization (BMO)
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.inlinehilite

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: null       # the package's docstrings are prose, not Google/NumPy sections
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_submodules: false
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: false
            separate_signature: true
            show_signature_annotations: true
            merge_init_into_class: true

exclude_docs: |
  study/sweeps/

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Using bmo3d:
      - Missions: missions.md
      - The command line: cli.md
      - The Python API: python-api.md
      - The viewer and recorded runs: viewer.md
      - Flying real vehicles safely: mavlink.md
      - Ground stations and the simulated autopilots: ground-stations.md
      - Sweeps and the study: sweeps.md
      - Crazyflies and aerodynamics: crazyflie.md
      - Your own planner: planners.md
      - Reinforcement learning environments: envs.md
      - Comparing planners: compare.md
  - The algorithm:
      - The algorithm: algorithm.md
      - Adaptive steps: adaptive_step.md
      - The niching variant: niching.md
      - "The CEC'2013 niching benchmark": cec2013.md
      - The study: study/README.md
  - Figures and guarantees:
      - Performance: performance.md
      - Large swarms: scale.md
      - Reliability: reliability.md
      - Conventions: conventions.md
  - The code:
      - The layout of the code: layout.md
  - API reference:
      - bmo3d: reference/bmo3d.md
      - bmo3d.algorithm.bmo: reference/algorithm-bmo.md
      - bmo3d.algorithm.planner: reference/algorithm-planner.md
      - bmo3d.algorithm.swarm: reference/algorithm-swarm.md
      - bmo3d.mission.schema: reference/mission-schema.md
      - bmo3d.mission.load: reference/mission-load.md
      - bmo3d.mission.run: reference/mission-run.md
      - bmo3d.safety.layer: reference/safety-layer.md
      - bmo3d.sim: reference/sim.md
      - bmo3d.viewer: reference/viewer.md
      - bmo3d.mavlink: reference/mavlink.md
      - bmo3d.sweep: reference/sweep.md
