"""Surface force laws shared by every solver (docs/model.md §2).

Pure, vectorized physics; no solver code lives here.
"""

from forces.vdw import (
    VanDerWaals,
    adhesion_parameter,
    derjaguin_force,
    dmt_pull_off,
    jkr_pull_off,
    jkr_separation,
    lever_jump_in_base,
    tabor_parameter,
    work_of_adhesion,
)

__all__ = [
    "VanDerWaals",
    "adhesion_parameter",
    "derjaguin_force",
    "dmt_pull_off",
    "jkr_pull_off",
    "jkr_separation",
    "lever_jump_in_base",
    "tabor_parameter",
    "work_of_adhesion",
]
