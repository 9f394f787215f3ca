"""vecontact: adhesion and deformation of viscoelastic particles.

This package holds what both solvers share and what sits above them: the
case (problem statement), the Result schema, observables, file output and
the ``vecontact`` command line. The physics of the surface force is in the
top-level package :mod:`forces`; the solvers are :mod:`halfspace` and
:mod:`fem`; :mod:`compare` judges them.
"""

__version__ = "0.1.0"

__all__ = ["__version__"]
