site_name: sysid
site_description: Robot system identification from motor current
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  font: false          # system fonts: the site reads offline and asks no third party
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.suggest
  palette:
    - scheme: default
      primary: indigo
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: ["."]
          options:
            show_source: false
            docstring_style: google
            members_order: source
            show_root_heading: true
            heading_level: 2
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The pipeline: pipeline.md
  - Stages:
      - Excite: stages/excite.md
      - Record and import: stages/record-import.md
      - Recording on a real arm (CANopen): stages/record-real.md
      - Fit: stages/fit.md
      - Payloads and drive gains: stages/payload-drive-gains.md
      - Export and check: stages/export-check.md
      - Runtime and scenarios: stages/runtime.md
      - Reach: stages/reach.md
  - Tutorials:
      - Real data, Kinova Gen3: tutorials/kinova.md
  - Robots, motors file, params.json: robots.md
  - Methods: methods.md
  - Architecture: architecture.md
  - Accuracy and speed: accuracy-speed.md
  - Troubleshooting: troubleshooting.md
  - Reference:
      - CLI: reference/cli.md
      - API: reference/api.md
  - Development: development.md
exclude_docs: |
  gen_cli.py
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
extra_css:
  - stylesheets/extra.css
