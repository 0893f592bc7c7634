site_name: camt-mpc
site_description: Observer-based LPV-MPC of a CAMT electric-vehicle drivetrain (Akbari et al., IEEE Access 2021), reproduced.
docs_dir: docs
site_dir: site
strict: true
nav:
  - Home: index.md
  - Results: results.md
  - Write your own controller: controllers.md
  - Paper notes: paper-notes.md
  - Online solver: solver.md
  - Campaigns: campaigns.md
  - Failure policy: failure-policy.md
  - Gear shifts: shift.md
  - Measures and certificates: measures.md
  - Driveline and faults: driveline.md
  - Deploy (C99 export): deploy.md
  - Testing: testing.md
  - Test review ledger: test-review.md
  - API reference:
      - Overview: api/index.md
      - Model: api/model.md
      - Observer design: api/design.md
      - Online MPC: api/online.md
      - Controllers: api/control.md
      - Simulation: api/sim.md
      - Studies: api/study.md
      - Figures, outputs, command line: api/tools.md
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2
