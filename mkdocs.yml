site_name: hydromj
site_description: Hydraulic actuators on MuJoCo, with online reinforcement learners for coordinated motion
docs_dir: docs
site_dir: site
# The griffe extension of the API reference (mkdocstrings' extensions below), not a page.
exclude_docs: |
  /api_extension.py
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            # The package's lazily imported public names, and the docstrings' Sphinx roles as links.
            extensions:
              - docs/api_extension.py:HydromjAPI
            docstring_style: google
            # The docstrings document parameters that share a meaning together ("a, b: ..."); the
            # signatures carry the types.
            docstring_options:
              warn_unknown_params: false
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
            show_signature_annotations: true
            separate_signature: true
            merge_init_into_class: true
nav:
  - Home: index.md
  - Tutorials:
      - Reproduce the paper: tutorials/reproduce.md
      - Cylinders on your own MuJoCo model: tutorials/cylinders.md
      - Train your RL agent: tutorials/rl.md
  - Guides:
      - Commands, keys and testing: usage.md
      - Modelling: modelling.md
      - Hydraulics beyond the paper: hydraulics.md
      - The SRV learner: learning.md
      - The experimental-rig twin: experimental.md
      - Two hydraulic arms: arms.md
      - Faults: faults.md
      - Deployment over UDP: deploy.md
      - Comparison: compare.md
      - System identification: identification.md
      - Design: design.md
      - Architecture: architecture.md
  - Results:
      - All results: results.md
      - Comparison (default budget): compare_default.md
      - Comparison (long budget): compare_long.md
  - API reference:
      - hydromj: reference/index.md
      - hydraulics: reference/hydraulics.md
      - rigs and simulator: reference/rig.md
      - environments: reference/envs.md
      - agents: reference/agents.md
      - identification: reference/identify.md
      - run loop and task pieces: reference/runner.md
      - config and base: reference/config.md
      - commands: reference/apps.md
