site_name: Textile cell planning
site_description: Which motion planner to trust for a robot cell, with evidence.
docs_dir: docs
site_dir: site
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Home: index.md
  - The commands: cli.md
  - The pipeline: pipeline.md
  - The cell: cell.md
  - Your own cell: own-cell.md
  - "cell.yaml reference": cell-yaml.md
  - The machine-tending cell: machine-tending.md
  - "MotionBenchMaker's problems": motionbenchmaker.md
  - "Fast classical search: rrtconnect-fast": fast-planning.md
  - Library: library.md
  - The learned planner: learned.md
  - Replays and notebooks: replays.md
  - Failure behaviour: failures.md
  - Comparisons on a cluster: cluster.md
  - Results:
      - All three segments: results/segments.md
      - The paper's question at its budget: results/paper-grid.md
      - "Every success certified: 500 tasks of each segment": results/certified-500.md
      - "Report: certified, 500 tasks of each segment": results/certified-500/report.md
      - "Proven shortcuts: 500 tasks of each segment again": results/proven-shortcut-500.md
      - "Report: proven shortcuts, 500 tasks of each segment": results/proven-shortcut-500/report.md
      - "Report: 500 tasks of each segment (before the certificate)": results/plan-compare-500/report.md
      - "Report: Drake's planners, 100 tasks": results/plan-compare-drake/report.md
      - "Report: gcs on the shipped regions": results/plan-compare-gcs-shipped/seed-0/report.md
      - "Table: TOPP-RA against Ruckig": results/plan-compare-ruckig/table.md
      - "Report: the grid (rl-report)": results/grid-report/report.md
      - The shipped policies: results/policies.md
      - "Report: the machine-tending cell, 100 tasks a move": results/machine-tending/report.md
      - "MotionBenchMaker: the classical planners": results/motionbenchmaker.md
      - "Report: MotionBenchMaker, the Panda's 700 problems": results/motionbenchmaker/panda/report.md
      - "Report: MotionBenchMaker, the UR5's problems": results/motionbenchmaker/ur5/report.md
      - "Report: MotionBenchMaker, the Panda's 700 problems, rrtconnect-fast": results/motionbenchmaker/panda-fast/report.md
      - "Report: rrtconnect-fast on the textile cell, 100 tasks a move": results/rrtconnect-fast/textile/report.md
      - "Report: rrtconnect-fast on the machine-tending cell, 100 tasks a move": results/rrtconnect-fast/machine-tending/report.md
  - Benchmarks: benchmarks.md
  - Architecture: ARCHITECTURE.md
  - Decisions:
      - decisions/index.md
      - decisions/gamma.md
      - decisions/route-reward.md
      - decisions/ou-noise.md
      - decisions/routing-rule.md
      - decisions/region-certification.md
      - decisions/ompl-quirks.md
      - decisions/cell-query.md
  - API reference: api.md
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
  # Result tables are the commands' own output files, included when the site is built.
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            heading_level: 3
