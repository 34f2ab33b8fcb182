# The documentation site: `make docs` (mkdocs build --strict) writes it to site/.
# docs/hooks/diagrams.py renders the diagram page from the real Drake Diagrams.
site_name: ballbot-drake
site_description: A ball-balancing robot in Drake, its LQR, and a DDPG residual policy
docs_dir: docs
site_dir: site
# Plain .html pages, so that the built site also reads from file://.
use_directory_urls: false
exclude_docs: |
  hooks/
  *.py
hooks:
  - docs/hooks/diagrams.py
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

extra_css:
  - stylesheets/extra.css

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
  palette:
    primary: indigo

nav:
  - Home: index.md
  - Using it: usage.md
  - The model: model.md
  - The controller: controller.md
  - The time step: time_step.md
  - Diagrams: diagrams.md
  - The gym adapter: gym.md
  - Training (DDPG): training.md
  - Results: results.md
  - Robustness: robustness.md
  - Benchmarks: benchmarks.md
  - API reference:
      - ballbot_drake.params: api/params.md
      - ballbot_drake.diagram: api/diagram.md
      - ballbot_drake.controllers: api/controllers.md
      - ballbot_drake.control: api/control.md
      - ballbot_drake.robot: api/robot.md
      - ballbot_drake.recovery: api/recovery.md
      - ballbot_drake.maps: api/maps.md
      - ballbot_drake.cells: api/cells.md
      - ballbot_drake.bound: api/bound.md
      - ballbot_drake.robustness: api/robustness.md
      - ballbot_drake.policy: api/policy.md
      - ballbot_drake.gym_env: api/gym_env.md
      - ballbot_drake.training (algorithms): api/ddpg.md
      - ballbot_drake.training.loop: api/loop.md

markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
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
            docstring_style: google
            show_root_heading: true
            heading_level: 1
            show_if_no_docstring: true
            show_source: false
            members_order: source
            show_signature_annotations: true
            separate_signature: true
            merge_init_into_class: true
            filters: ["!^_"]
