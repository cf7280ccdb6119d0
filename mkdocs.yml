# The documentation site: `make docs` builds it (strict: a broken link, a missing reference or a docstring
# warning fails the build) into build/site; `make test` builds it too.
site_name: dmptamp
site_description: Task and motion planning with DMPs shaped by PI^BB and a learned action policy
docs_dir: docs
site_dir: build/site
strict: true
theme:
  name: material
  features: [navigation.sections, content.code.copy]
hooks:
  - scripts/docs_hooks.py
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: google   # the one style of the public API's docstrings (ruff D in `make lint`)
            docstring_options:
              warn_unknown_params: true
              warn_missing_types: false
            show_source: false
            show_root_heading: true
            heading_level: 2
            members_order: source
            docstring_section_style: list
            show_if_no_docstring: false
markdown_extensions:
  - tables
  - toc:
      permalink: true
      slugify: !!python/object/apply:pymdownx.slugs.slugify {kwds: {case: lower}}   # GitHub's anchors
  - admonition
  - pymdownx.superfences
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
nav:
  - Getting started: index.md
  - Using dmptamp: usage.md
  - Tutorials:
      - Your own task: own-task.md
      - Towers and free places: towers.md
      - Feedback from motion: feedback.md
      - Your own arm and hand: own-arm.md
      - Your own demonstration: demonstration.md
      - Reacting to people: reacting.md
      - Faults and execution monitoring: faults.md
      - Experiments at scale (workers, Ray): scale.md
      - Gymnasium: gymnasium.md
  - Command reference: cli.md
  - Python API reference: api.md
  - Results next to the thesis: results.md
  - Concepts, glossary, limitations: design.md
  - The IDTMP-style planner: idtmp.md
  - Development: development.md
