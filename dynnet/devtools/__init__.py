"""Tools for working on dynnet itself (not needed to use it): ``python -m dynnet.devtools.imports``
prints the package's import graph."""
