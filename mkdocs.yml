# Docs site: python -m mkdocs build --strict  (install with: pip install -e '.[docs]')
site_name: grasp
site_description: Grip forces and fingertip design for robot hands with soft (power-law) fingertips
docs_dir: docs
site_dir: build/site  # build/ is git-ignored
strict: true
theme:
  name: mkdocs

# Strict mode turns every warning into a build failure: a broken link between pages, a link to
# a missing anchor, or an unresolved mkdocstrings cross-reference ([Name][grasp.x.Name]).
validation:
  nav:
    omitted_files: warn
    not_found: warn
    absolute_links: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn

exclude_docs: |
  *.py

markdown_extensions:
  - toc:
      permalink: true
  - tables
  - admonition
  - pymdownx.superfences
  - pymdownx.highlight

plugins:
  - search
  - autorefs
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            extensions:
              - docs/reference/sphinx_roles.py:SphinxRoles
            docstring_style: google
            docstring_options:
              # Types come from the signatures; a parameter documented in the docstring
              # but missing from the signature still fails the build (warn_unknown_params).
              warn_missing_types: false
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_signature_annotations: false
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2
            merge_init_into_class: true
            show_if_no_docstring: true

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Tutorial: tutorial.md
  - Theory: theory.md
  - Solvers: solvers.md
  - Hands: hands.md
  - Objects and meshes: objects.md
  - Viewer: viewer.md
  - Fingertip design: design.md
  - Grasp quality: quality.md
  - Planner engine: planner.md
  - Grasp synthesis: synthesis.md
  - Performance: performance.md
  - Reliability: reliability.md
  - Architecture: architecture.md
  - File formats: formats.md
  - Commands:
      - grasp solve: cli-solve.md
      - grasp design: cli-design.md
      - grasp fit: cli-fit.md
      - grasp paper: cli-paper.md
      - grasp simulate: simulate.md
      - grasp fidelity: fidelity.md
      - grasp synthesize: cli-synthesize.md
      - grasp hands, grasp materials: cli-catalog.md
  - API reference:
      - grasp: reference/grasp.md
      - grasp.geometry: reference/geometry.md
      - grasp.contact: reference/contact.md
      - grasp.grasping: reference/grasping.md
      - grasp.hands: reference/hands.md
      - grasp.solvers: reference/solvers.md
      - grasp.sim: reference/sim.md
      - grasp.design: reference/design.md
      - grasp.synthesis: reference/synthesis.md
      - grasp.viz: reference/viz.md
      - grasp.quality: reference/quality.md
      - grasp.resources: reference/resources.md
