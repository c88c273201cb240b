# The documentation site: `mkdocs build --strict` (scripts/test.sh; warnings are errors).
# Local preview: .venv/bin/mkdocs serve. Pages are Markdown in docs/; docs/hooks.py adds the
# figures drawn at build time and the notebooks of examples/ (executed while building;
# PKMSENS_DOCS_EXECUTE=false renders them unexecuted, a quick preview).
site_name: pkmsens
site_description: Sensitivity and tolerance analysis of Delta-linear parallel kinematic machines
docs_dir: docs
site_dir: build/docs
strict: true
use_directory_urls: false

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Concepts: concepts.md
  - Mathematical reference: math.md
  - User guide:
      - Calibrate your delta printer: delta-printer.md
      - Tolerance specifications: tolerances.md
      - Tolerance synthesis: synthesis.md
      - Machine files: machine-files.md
      - Command line: cli.md
  - Reference:
      - Python API (guide): api/python.md
      - Python API (from the docstrings): api/reference.md
      - C++ API: api/cpp.md
  - Architecture: architecture.md
  # docs/hooks.py appends "Notebooks" with one page per examples/*.ipynb.

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - toc.follow

markdown_extensions:
  - attr_list
  - admonition
  - md_in_html
  - tables
  - footnotes
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.details

extra_javascript:  # KaTeX bundled (docs/javascripts/katex/, MIT): formulas typeset offline
  - javascripts/katex/katex.min.js
  - javascripts/katex/auto-render.min.js
  - javascripts/katex.js

extra_css:
  - javascripts/katex/katex.min.css

exclude_docs: |
  *.py
  __pycache__/

hooks:
  - docs/hooks.py

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          # Static analysis (griffe): the pure-Python modules of python/pkmsens and the type
          # stubs of the compiled module (_core.pyi); nothing is imported.
          paths: [python]
          options:
            docstring_style: null
            show_source: false
            show_root_heading: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: true
            heading_level: 2
  - mkdocs-jupyter:
      include: ["*.ipynb"]   # the notebooks docs/hooks.py adds from examples/
      execute: false   # docs/hooks.py executes the notebooks (in parallel) before the build
      allow_errors: false
      cache: false
      include_source: true

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
