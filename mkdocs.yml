# 'make docs' builds the site into site/ (strict: any warning is an error).
site_name: mlncla
site_description: Markov logic networks with cumulative learning (MLN-CLA)
docs_dir: docs
site_dir: site
strict: true
theme:
  name: mkdocs
nav:
  - Home: index.md
  - Command line: cli.md
  - Python API: python-api.md
  - Inference: inference.md
  - Alchemy compatibility: alchemy.md
  - Knowledge base: knowledge-base.md
  - Online structure learning: osl.md
  - Service and dashboard: service.md
  - Speed: speed.md
  - Performance: performance.md
  - Results: results.md
  - Reference:
      - syntax: reference/syntax.md
      - model: reference/model.md
      - grounding: reference/grounding.md
      - inference: reference/inference.md
      - learning: reference/learning.md
      - structure: reference/structure.md
      - knowledge: reference/knowledge.md
      - store: reference/store.md
      - service: reference/service.md
      - options: reference/options.md
      - errors: reference/errors.md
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
            show_submodules: false
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: true
            show_signature_annotations: true
            separate_signature: true
markdown_extensions:
  - toc:
      permalink: true
