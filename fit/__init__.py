"""Parameters from measured force curves (``vecontact fit``).

:func:`fit.data.read_curve` reads a CSV or AFM instrument file into a
:class:`fit.data.Curve`; :func:`fit.engine.fit_curves` fits a case's
free parameters to one or more curves with the half-space solver driven
by each curve's measured trajectory (:mod:`fit.forward`).
"""

from fit.data import Curve, read_curve

__all__ = ["Curve", "read_curve"]
