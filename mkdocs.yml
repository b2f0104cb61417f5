# The documentation site: `make docs` builds it into site/ (git-ignored) with
# `mkdocs build --strict`, so any warning fails the build (and CI: .ci/run calls `make docs`).
# The pages are the Markdown files of docs/, which read the same on GitHub; the API reference
# (docs/api/) is generated from the numpy-style docstrings of bot_env and agents.
site_name: bot_env
site_description: >-
  Bearings-only tracking with trajectory control: a Gymnasium environment with PyRAM
  acoustics, and the quantized-MDP planner against classical and RL baselines
docs_dir: docs
site_dir: site
# pages as folders (page/index.html): browse the built site through a local server,
# `python3 -m http.server -d site` (page.html names would collide with docs/results/report.html)
# no repo_url: links from a page to a file outside docs/ (configs/, scripts/, ...) become the
# file's repository path as text (docs/_hooks/repo_links.py); with a repo_url they would link
# to the file on the host instead
exclude_docs: |
  /_hooks/
validation:
  omitted_files: warn  # every page must be in the nav below
  not_found: warn  # a link to a missing page or file
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn  # a link to a heading that does not exist (GitHub's slugs, toc below)

hooks:
  - docs/_hooks/repo_links.py

theme:
  name: material
  font: false  # the system fonts: nothing is fetched from outside when a page is opened
  features:
    - navigation.sections
    - navigation.top
    - navigation.indexes
    - toc.follow
    - search.highlight
    - content.code.copy
  palette:
    - scheme: default
      primary: indigo
      toggle: {icon: material/brightness-7, name: Dark mode}
    - scheme: slate
      primary: indigo
      toggle: {icon: material/brightness-4, name: Light mode}

extra_css:
  - stylesheets/extra.css

markdown_extensions:
  - toc:
      permalink: true
      # GitHub's heading anchors, so that a link like benchmarks.md#training-throughput works
      # on the site and on GitHub alike
      slugify: !!python/object/apply:pymdownx.slugs.slugify {kwds: {case: lower}}
  - tables
  - admonition
  - attr_list
  - md_in_html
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
            docstring_style: numpy
            extensions:  # Sphinx roles (:class:`x`) in the docstrings shown as code
              - docs/_hooks/griffe_roles.py:SphinxRoles
            docstring_section_style: list
            show_root_heading: true
            show_root_full_path: true
            show_source: false
            show_signature_annotations: true
            separate_signature: true
            signature_crossrefs: false
            members_order: source
            merge_init_into_class: true
            show_if_no_docstring: false
            filters: ["!^_"]
            heading_level: 2

nav:
  - Home: index.md
  - Getting started: getting_started.md
  - The environment:
      - Spaces, rewards and info keys: environment.md
      - Scenarios: scenarios.md
      - Scenario validation: validation.md
      - Ocean acoustics: acoustics.md
  - Agents:
      - The agents: agents.md
      - The planner's method: method.md
  - RL:
      - RL baselines: rl.md
      - Training with SB3, rl-zoo3 and bot train: rl_researchers.md
      - Tuning studies: tuning/README.md
  - Results:
      - Results: results.md
      - The published report: results/report.md
      - The summary table: results/summary.md
  - Benchmarks:
      - Benchmarks: benchmarks.md
      - Benchmark studies: benchmarks_log.md
  - Architecture: architecture.md
  - A Ray cluster: cluster.md
  - API reference:
      - api/index.md
      - bot_env: api/bot_env.md
      - bot_env.acoustics: api/bot_env.acoustics.md
      - bot_env.envs: api/bot_env.envs.md
      - bot_env.models: api/bot_env.models.md
      - bot_env.ocean: api/bot_env.ocean.md
      - bot_env.render: api/bot_env.render.md
      - bot_env.scenario: api/bot_env.scenario.md
      - bot_env.sim: api/bot_env.sim.md
      - bot_env.tma: api/bot_env.tma.md
      - agents: api/agents.md
      - agents.planning: api/agents.planning.md
      - agents.rl: api/agents.rl.md
      - agents.experiments: api/agents.experiments.md
      - agents.cli: api/agents.cli.md
