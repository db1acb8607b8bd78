site_name: mofql
site_description: Multi-objective fuzzy Q-learning for continuous state and action spaces
docs_dir: docs
strict: true

# The reproduction's archive (2,400 files of runs) is data for `mofql report`, not pages.
exclude_docs: |
  reproduction/results/
  benchmarks/suite-*/
  _ext/

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.suggest

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Concepts: concepts.md
  - Guides:
      - Training on your environment: guides/your-environment.md
      - Reading and exporting controllers: controllers.md
      - Sweeps and clusters: guides/sweeps.md
      - Reproducing the paper: guides/reproducing.md
      - Faults and exit codes: guides/faults.md
  - Benchmarks: benchmarks.md
  - Performance: performance.md
  - Paper notes: paper-notes.md
  - Extending: extending.md
  - API reference:
      - api/index.md
      - Agents: api/agents.md
      - Rule bases: api/rule-bases.md
      - Pareto sets: api/pareto.md
      - The reach-avoid game: api/game.md
  - Changelog: changelog.md
  - Reproduction report: reproduction/report.md

not_in_nav: |
  reproduction/NOTES.md
  benchmarks/budget-*.md

markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true

extra_javascript:
  - javascripts/mathjax.js
  - https://cdn.jsdelivr.net/npm/mathjax@3/es5/tex-mml-chtml.js

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            members_order: source
            filters: ["!^_"]
            heading_level: 2
            inherited_members: true
            show_if_no_docstring: true
            merge_init_into_class: true
            separate_signature: true
            show_signature_annotations: true
            signature_crossrefs: false
            extensions:
              - docs/_ext/sphinx_roles.py:SphinxRoles

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
