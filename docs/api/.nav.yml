# The API reference's pages in reading order; any other page here (api/other.md, generated when
# a module is missing from the area pages) follows.
nav:
  - index.md
  - network.md
  - scheduler.md
  - collision.md
  - contact.md
  - formulas.md
  - inspection.md
  - results.md
  - testing.md
  - glob: "*"
    ignore_no_matches: true
