# The site's navigation (mkdocs-awesome-nav). Pages listed here come first, in this order; every
# other page or folder of docs/ is added after them by the "*" pattern, so a new page needs no entry.
nav:
  - Home: index.md
  - tutorial.md
  - worked-example.md
  - vocabulary.md
  - formalism.md
  - converging.md
  - certificate.md
  - options.md
  - scenarios.md
  - scenario-format.md
  - results-format.md
  - studies.md
  - testing.md
  - glob: "*"
    ignore_no_matches: true
  - API reference: api
