site_name: dynnet
site_description: Dynamic networks for the deformation of penetrating 3D objects
docs_dir: docs
strict: true
hooks:
  - docs/.mkdocs/hooks.py
theme:
  name: material
  font: false          # no web fonts: the site works offline
  features:
    - navigation.sections
    - content.code.copy
plugins:
  - search
  - awesome-nav
  - mkdocs-jupyter:
      # docs/notebooks/*.ipynb are stored without outputs and executed by every build (a real
      # kernel; an error in a cell fails the build). DYNNET_DOCS_EXECUTE=false renders them
      # unexecuted (tests/test_docs_site.py: tests/test_notebooks.py executes them itself).
      include: ["*.ipynb"]
      execute: !ENV [DYNNET_DOCS_EXECUTE, true]
      allow_errors: false
      cache: false
      include_source: true
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            extensions:
              - docs/.mkdocs/docstrings.py:DynnetDocstrings
            show_source: false
            show_if_no_docstring: true     # constants and fields, with their values
            filters: ["!^_[^_]", "!^__(post_init|repr|eq|hash|all)__$"]
            show_root_heading: true
            members_order: source
            merge_init_into_class: true
            separate_signature: true
            show_signature_annotations: true
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
