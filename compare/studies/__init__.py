"""Studies of the half-space error: finite size, Poisson/holder, relaxation, convergence,
layer thickness.

Each study is one function with defaults, returning a :class:`Study`
(data only); :func:`write_study` writes its CSV and PNG.
"""

from compare.studies.common import Study, fit_power_law, observed_order
from compare.studies.convergence import convergence
from compare.studies.finite_size import finite_size, sphere_case
from compare.studies.output import plot_study, study_csv, write_study
from compare.studies.thickness import layer_case, thickness
from compare.studies.variants import poisson_holder, relaxation

__all__ = [
    "STUDIES",
    "Study",
    "convergence",
    "finite_size",
    "fit_power_law",
    "layer_case",
    "observed_order",
    "plot_study",
    "poisson_holder",
    "relaxation",
    "sphere_case",
    "study_csv",
    "thickness",
    "write_study",
]

#: study name -> function(case, *, cache, **settings) -> Study
STUDIES = {
    "finite_size": finite_size,
    "poisson_holder": poisson_holder,
    "relaxation": relaxation,
    "convergence": convergence,
    "thickness": thickness,
}
