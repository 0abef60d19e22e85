site_name: cad2sim
site_description: From CAD frames (two-frame convention) to validated kinematics, dynamics and simulator models
docs_dir: docs
strict: true
use_directory_urls: false  # pages open from files as well as from a server
theme:
  name: material
  features: [navigation.sections, content.code.copy, search.highlight]
markdown_extensions:
  - admonition
  - tables
  - toc: {permalink: true}
  - pymdownx.superfences
  - pymdownx.snippets: {check_paths: true}
  - mkdocs-click
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            show_source: false
            show_root_heading: true
            heading_level: 3
            members_order: source
            docstring_style: google
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
not_in_nav: |
  openrave-format.md
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Inputs:
      - The model folder: model-folder.md
      - From FreeCAD: freecad.md
      - From STEP: step.md
      - Robots (URDF, MJCF, SDFormat): robots.md
      - Closed loops: closed-loops.md
  - Outputs:
      - Export and verify: export-verify.md
      - Generated C: codegen.md
      - Dynamics and loads: dynamics.md
      - Workspace maps: workspace.md
      - The viewer: viewer.md
      - The report: report.md
  - Reference:
      - Commands: cli.md
      - Python API: api.md
      - Python guide: python.md
      - Hostile inputs and trust: trust.md
      - Speed: speed.md
  - Design:
      - The method: method.md
      - Architecture: architecture.md
      - Layout of the source: layout.md
      - Changelog: changelog.md
