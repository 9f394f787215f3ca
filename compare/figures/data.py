"""The seven figures of docs/model.md §8: one function per figure, data only.

Each ``figure_N(*, reduced=False, cache=None, fem=False)`` returns a
:class:`~compare.figures.model.FigureData`. ``reduced`` uses fewer speeds
and a looser step tolerance (for tests); ``cache`` shares runs between
figures (figures 1, 2 and 7 share the A = 1e-20 J loops, 3, 4, 5 and 7 the
A = 1e-19 J ones); ``fem`` adds FEM points where one run suffices (the
1 um/s loop of figure 3 and its pull-off in figure 7), if the FEM exists.
A run that fails is left out and named in ``notes``.
"""

from __future__ import annotations

import numpy as np

from compare.figures.cases import E_0, E_INF, FULL, NM, REDUCED, UM_S, published_case, try_run
from compare.figures.model import FigureData, Series, approach_series, loop_series
from compare.runner import RunCache
from forces import derjaguin_force, jkr_pull_off
from vecontact.drive import APPROACH
from vecontact.observables import pull_off_force

__all__ = ["FIGURES", "figure_1", "figure_2", "figure_3", "figure_4", "figure_5", "figure_6",
           "figure_7"]

A_LOW, A_HIGH = 1e-20, 1e-19


def _setup(reduced: bool, cache: RunCache | None):
    return (REDUCED if reduced else FULL), (cache or RunCache())


def _speed_label(v: float) -> str:
    return f"{v / UM_S:g} um/s"


def _static(st, cache, fig, hamaker, modulus, make):
    case = published_case(st, hamaker=hamaker, static_modulus=modulus)
    r = try_run(cache, case, fig.notes, f"static E = {modulus:g} Pa")
    if r is not None:
        fig.series.append(make(r, f"static E = {modulus / 1e9:g} GPa", "static", modulus_Pa=modulus))


def figure_1(*, reduced: bool = False, cache: RunCache | None = None, fem: bool = False) -> FigureData:
    """u(0) vs h0 on approach, A = 1e-20 J: speeds, static E_inf and E_0, CDA."""
    st, cache = _setup(reduced, cache)
    fig = FigureData(1, "Central deformation on approach, A = 1e-20 J", "h0_m", "u0_m",
                     "nominal separation h0 (nm)", "central deformation u(0) (nm)", xlim=(-2, 10))
    for v in st.fig1_speeds:
        for method, kind, label in ((None, "viscoelastic", ""), ("cda", "cda", "CDA ")):
            case = published_case(st, hamaker=A_LOW, speed=v, method=method)
            r = try_run(cache, case, fig.notes, f"{label}{_speed_label(v)}")
            if r is not None:
                fig.series.append(approach_series(r, label + _speed_label(v), kind, speed_m_s=v))
    for modulus in (E_INF, E_0):
        _static(st, cache, fig, A_LOW, modulus, approach_series)
    return fig


def figure_2(*, reduced: bool = False, cache: RunCache | None = None, fem: bool = False) -> FigureData:
    """F vs h0 on approach, A = 1e-20 J, with the rigid Derjaguin force."""
    st, cache = _setup(reduced, cache)
    fig = FigureData(2, "Force on approach, A = 1e-20 J", "h0_m", "force_N",
                     "nominal separation h0 (nm)", "force F (nN)", xlim=(0, 10))
    for v in st.fig2_speeds:
        r = try_run(cache, published_case(st, hamaker=A_LOW, speed=v), fig.notes, _speed_label(v))
        if r is not None:
            fig.series.append(approach_series(r, _speed_label(v), "viscoelastic", speed_m_s=v))
    case = published_case(st, hamaker=A_LOW, speed=st.fig2_speeds[0])
    h0 = np.linspace(10 * NM, 0.45 * NM, 400)
    rigid = derjaguin_force(h0, case.radius, A_LOW, case.forces.z0)
    fig.series.append(Series("rigid (Derjaguin 2 pi R W(h0))", "rigid",
                             {"h0_m": h0, "force_N": rigid, "branch": np.full(len(h0), APPROACH)}))
    pre = [s.data["force_N"][s.data["h0_m"] > 0] for s in fig.series if s.kind == "viscoelastic"]
    low = min((p.min() for p in pre if len(p)), default=rigid.min()) * 1e9
    fig.ylim = (1.15 * low, -0.4 * low)
    return fig


def _loops(st, cache, fig, make, fem: bool) -> None:
    for v in st.fig3_speeds:
        r = try_run(cache, published_case(st, hamaker=A_HIGH, speed=v), fig.notes, _speed_label(v))
        if r is not None:
            fig.series.append(make(r, _speed_label(v), "viscoelastic", speed_m_s=v))
    if fem:
        case = published_case(st, hamaker=A_HIGH, speed=UM_S)
        r = try_run(cache, case, fig.notes, "FEM 1 um/s", solver="fem")
        if r is not None:
            fig.series.append(make(r, "FEM 1 um/s", "fem", speed_m_s=UM_S))


def figure_3(*, reduced: bool = False, cache: RunCache | None = None, fem: bool = False) -> FigureData:
    """Loading-unloading loops, A = 1e-19 J: static E_inf and speeds."""
    st, cache = _setup(reduced, cache)
    fig = FigureData(3, "Loading-unloading loops, A = 1e-19 J", "h0_m", "force_N",
                     "nominal separation h0 (nm)", "force F (nN)")
    _static(st, cache, fig, A_HIGH, E_INF, loop_series)
    _loops(st, cache, fig, loop_series, fem)
    return fig


def figure_4(*, reduced: bool = False, cache: RunCache | None = None, fem: bool = False) -> FigureData:
    """Contact radius along the loops of figure 3, static E = 1 and 10 GPa."""
    st, cache = _setup(reduced, cache)
    fig = FigureData(4, "Contact radius along the loops, A = 1e-19 J", "h0_m", "contact_radius_m",
                     "nominal separation h0 (nm)", "contact radius a (nm)")
    for modulus in (E_INF, E_0):
        _static(st, cache, fig, A_HIGH, modulus, loop_series)
    _loops(st, cache, fig, loop_series, fem)
    return fig


def _profile_series(fig, result, kind, label, levels, z0, **params) -> int:
    prof = result.profiles
    if prof is None:
        return 0
    n = 0
    for k in range(len(prof)):
        if np.min(np.abs(prof.h0[k] - np.array(levels))) > 1e-3 * z0:
            continue
        panel = 0 if prof.branch[k] == APPROACH else 1
        fig.series.append(Series(
            f"{label} h0 = {prof.h0[k] / NM + 0.0:.0f} nm", kind,
            {"r_m": prof.r, "gap_m": prof.gap[k]},
            {**params, "h0_m": float(np.round(prof.h0[k] / NM, 9) * NM), "branch": prof.branch[k]},
            panel=panel,
        ))
        n += 1
    return n


def figure_5(*, reduced: bool = False, cache: RunCache | None = None, fem: bool = False) -> FigureData:
    """Surface shapes h(r) every 2 nm at 2 um/s, A = 1e-19 J; static shapes.

    The static shapes (E_inf and E_0) are the profiles the static paths
    of figures 3 and 4 save at the same h0 levels. Where a static path
    has too few of them, an elastic body (E_inf or E_0) is driven by the
    same triangle instead: with no creep the time-stepped solution follows
    the equilibrium path and saves every level.
    """
    st, cache = _setup(reduced, cache)
    fig = FigureData(5, "Surface shapes at 2 um/s, A = 1e-19 J", "r_m", "gap_m", "radius r (nm)",
                     "local separation h(r) (nm)", panels=("loading", "unloading"),
                     xlim=(0, 700), ylim=(0, 12))
    v = st.fig5_speed
    case = published_case(st, hamaker=A_HIGH, speed=v)
    r = try_run(cache, case, fig.notes, _speed_label(v))
    if r is not None:
        _profile_series(fig, r, "viscoelastic", _speed_label(v), st.fig5_levels, case.forces.z0,
                        speed_m_s=v)
    want = 2 * len(st.fig5_levels) - 1  # the turning level is saved once
    for modulus in (E_INF, E_0):
        label = f"static E = {modulus / 1e9:g} GPa"
        trial = FigureData(5, "", "r_m", "gap_m", "", "", panels=fig.panels)
        res = try_run(cache, published_case(st, hamaker=A_HIGH, static_modulus=modulus),
                      fig.notes, label)
        n = 0 if res is None else _profile_series(trial, res, "static", label, st.fig5_levels,
                                                  case.forces.z0, modulus_Pa=modulus)
        if n < want:  # the static path saved too few levels: step an elastic body instead
            elastic = case.with_overrides({"material": {"E": modulus}})
            res = try_run(cache, elastic, fig.notes, f"{label} (elastic body, same triangle)")
            if res is not None:
                alt = FigureData(5, "", "r_m", "gap_m", "", "", panels=fig.panels)
                if _profile_series(alt, res, "static", label, st.fig5_levels, case.forces.z0,
                                   modulus_Pa=modulus) > n:
                    trial = alt
        fig.series += trial.series
        if len(trial.series) < want:
            fig.notes.append(f"{label}: shapes at {len(trial.series)} of {want} h0 levels only")
    return fig


def figure_6(*, reduced: bool = False, cache: RunCache | None = None, fem: bool = False) -> FigureData:
    """Loops with different turning points, A = 1e-20 J, 1 um/s."""
    st, cache = _setup(reduced, cache)
    fig = FigureData(6, "Loops with different turning points, A = 1e-20 J, 1 um/s", "h0_m",
                     "force_N", "nominal separation h0 (nm)", "force F (nN)")
    for turn in st.fig6_turns:
        case = published_case(st, hamaker=A_LOW, speed=st.fig6_speed, turn=turn)
        r = try_run(cache, case, fig.notes, f"turn {turn / NM:g} nm")
        if r is not None:
            fig.series.append(loop_series(r, f"turn at {turn / NM:g} nm", "viscoelastic",
                                          turn_m=turn, pull_off_N=pull_off_force(r)))
    return fig


def figure_7(*, reduced: bool = False, cache: RunCache | None = None, fem: bool = False) -> FigureData:
    """Pull-off / (1.5 pi R gamma) vs speed for three Hamaker constants."""
    st, cache = _setup(reduced, cache)
    fig = FigureData(7, "Adhesion vs drive speed", "speed_m_s", "pull_off_over_jkr",
                     "drive speed |dh0/dt| (um/s)", "pull-off force / (1.5 pi R gamma)",
                     xscale=1e6, yscale=1.0, logx=True)
    for hamaker in st.fig7_hamakers:
        speeds, values, forces = [], [], []
        for v in st.fig7_speeds:
            case = published_case(st, hamaker=hamaker, speed=v)
            r = try_run(cache, case, fig.notes, f"A = {hamaker:g} J, {_speed_label(v)}")
            if r is None:
                continue
            jkr = jkr_pull_off(case.radius, case.work_of_adhesion)
            speeds.append(v)
            forces.append(pull_off_force(r))
            values.append(forces[-1] / jkr)
        fig.series.append(Series(f"A = {hamaker:g} J", "viscoelastic",
                                 {"speed_m_s": np.array(speeds), "pull_off_over_jkr": np.array(values),
                                  "pull_off_N": np.array(forces)}, {"hamaker_J": hamaker}))
        case = published_case(st, hamaker=hamaker, static_modulus=E_INF)
        r = try_run(cache, case, fig.notes, f"static A = {hamaker:g} J")
        if r is not None:
            jkr = jkr_pull_off(case.radius, case.work_of_adhesion)
            fig.series.append(Series(f"static E_inf, A = {hamaker:g} J", "static",
                                     {"speed_m_s": np.array([np.nan]),
                                      "pull_off_over_jkr": np.array([pull_off_force(r) / jkr]),
                                      "pull_off_N": np.array([pull_off_force(r)])},
                                     {"hamaker_J": hamaker}))
    if fem and A_HIGH in st.fig7_hamakers:
        case = published_case(st, hamaker=A_HIGH, speed=UM_S)
        r = try_run(cache, case, fig.notes, "FEM 1 um/s", solver="fem")
        if r is not None:
            p = pull_off_force(r)
            fig.series.append(Series("FEM, A = 1e-19 J", "fem", {
                "speed_m_s": np.array([UM_S]),
                "pull_off_over_jkr": np.array([p / jkr_pull_off(case.radius, case.work_of_adhesion)]),
                "pull_off_N": np.array([p])}, {"hamaker_J": A_HIGH}))
    return fig


#: figure number -> function
FIGURES = {1: figure_1, 2: figure_2, 3: figure_3, 4: figure_4, 5: figure_5, 6: figure_6, 7: figure_7}
