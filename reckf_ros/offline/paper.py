"""``evaluate --paper``: the paper's filters beside the production estimators (no ROS).

The paper-mode pair (:mod:`reckf_ros.estimators.paper`: x = [m] with the
nonlinear h of Eq. 3, x = [a] with the loads of Eq. 4-5, the embedded rule,
the SVD square root, Eq. 27 as printed) runs on the same pass over the bag as
the production estimators, under the same parameters, and the comparison of
the paper's Tables 4/5 is printed for all four: paper-RECKF, paper-CKF,
production RECKF, production CKF.

The knob rule (issue 16): a parameter that cannot act in the configuration
run is reported as having no effect there (:func:`knob_notes`), never
silently ignored.
"""
from __future__ import annotations

import math
from typing import Any, Mapping, Optional, Sequence

from .. import parameters
from ..estimators.paper import (PAPER_IGNORED, PAPER_ROBUST_BOUND_KG, PaperCGEstimator,
                                PaperMassEstimator)

#: result key of each paper-mode run -> the algorithm it runs
PAPER_RUNS = {'paper_reckf': 'reckf', 'paper_ckf': 'ckf'}
#: the comparison's rows, in the order printed: result key -> label
ROWS = {'paper_reckf': 'paper-mode RECKF', 'paper_ckf': 'paper-mode CKF',
        'reckf': 'production RECKF', 'ckf': 'production CKF'}
ESTIMATORS = (PaperMassEstimator, PaperCGEstimator)


def runs(algorithms: Sequence[str]) -> dict[str, str]:
    """The paper-mode runs for the production ``algorithms``: {result key: algorithm}."""
    return {key: alg for key, alg in PAPER_RUNS.items() if alg in algorithms}


def _changed(params: Mapping[str, Any], name: str) -> bool:
    return name in params and params[name] != parameters.PARAMS[name].default


def knob_notes(mass_params: Mapping[str, Any], cg_params: Mapping[str, Any],
               paper: bool, algorithms: Sequence[str]) -> list[str]:
    """What a changed parameter does not act on in this run, one sentence each.

    * ``cubature_rho``: the production estimators' h is linear in the state and
      f a random walk, so their filters never evaluate the embedded rule
      (docs/equations.md); it acts in the paper-mode RECKF only, not in a CKF.
    * with ``paper``, the parameters of the production filter model the
      paper's filter has not (:data:`~reckf_ros.estimators.paper.PAPER_IGNORED`).
    """
    notes = []
    both = {**cg_params, **mass_params}
    if _changed(both, 'cubature_rho'):
        where = ('acts in the paper-mode RECKF' if paper and 'reckf' in algorithms else
                 'acts in --paper (paper-mode RECKF)' if not paper else
                 'and none in the paper-mode CKF (--algorithm ckf: no embedded rule)')
        notes.append(f'cubature_rho: no effect in the production estimators (linear '
                     f'measurement, random walk: the embedded rule never runs); {where}')
    if paper:
        for name, why in PAPER_IGNORED.items():
            if _changed(mass_params, name) or _changed(cg_params, name):
                notes.append(f'{name}: no effect in the paper-mode filters ({why}); '
                             f'acts in the production estimators')
    return notes


def settings(mass_params: Mapping[str, Any], cg_params: Mapping[str, Any]) -> dict:
    """The paper-mode filter settings of a run (JSON-ready; r_mass_source says
    whether ``robust_bound`` gave r or :data:`PAPER_ROBUST_BOUND_KG` did)."""
    given = mass_params.get('robust_bound', math.inf)
    finite = math.isfinite(given)
    return {'cubature_rho': mass_params.get('cubature_rho'),
            'robust_bound_kg': given if finite else PAPER_ROBUST_BOUND_KG,
            'robust_bound_source': 'robust_bound' if finite else 'paper default',
            'cg_robust_bound_m': cg_params.get('cg_robust_bound'),
            'cg_robust_bound_source': 'cg_robust_bound'}


def describe(setting: Mapping[str, Any]) -> str:
    """One line: the r and rho the paper-mode filters ran with, and where from."""
    r = setting['robust_bound_kg']
    src = ('robust_bound' if setting['robust_bound_source'] == 'robust_bound' else
           'robust_bound is .inf (the production default), so the paper default; '
           '--set robust_bound=KG to choose')
    return (f'paper mode: x = [m], h = (sum F - drag)/m - g f_roll; x = [a], h = loads of '
            f'Eq. (4)-(5), h fixed at cg_height; embedded rule rho = '
            f'{setting["cubature_rho"]:g}, SVD square root, Eq. (27) as printed with '
            f'r = {r:g} kg ({src}) and r = {setting["cg_robust_bound_m"]:g} m (cg_robust_bound)')


def _fmt(value, digits: int, signed: bool = False) -> str:
    if value is None:
        return 'n/a'
    return f'{value:+.{digits}f}' if signed else f'{value:.{digits}f}'


def format_comparison(bag, scores: Mapping[str, Mapping[str, Any]], results=None,
                      setting: Optional[Mapping[str, Any]] = None,
                      paper_rmse: Optional[Mapping[str, tuple]] = None) -> str:
    """The paper's comparison (Tables 4/5) for every run: RMSE and final error of m
    and a, and the Eq. (27) counters; the paper's own RMSE last when ``paper_rmse``
    ({'ckf': (m, a), 'reckf': (m, a)}) is given."""
    keys = [k for k in ROWS if k in scores]
    head = ('filter', 'm RMSE [kg]', 'a RMSE [m]', 'm final [kg]', 'a final [m]',
            'not PD m/a')
    widths = (20, 13, 12, 14, 12, 12)

    def row(cells):
        return ''.join(str(c).ljust(w) if i == 0 else str(c).rjust(w)
                       for i, (c, w) in enumerate(zip(cells, widths)))

    lines = [f'The paper\'s comparison, {bag}: the paper\'s filters as printed beside the '
             f'production estimators (same inputs)']
    if setting:
        lines.append(describe(setting))
    lines.append(row(head))
    for k in keys:
        s = scores[k]
        counters = ''
        if results is not None and k in results:
            r = results[k]
            counters = (f'{r.mass_estimator.filter.robust_not_pd}/'
                        f'{r.cg_estimator.filter.robust_not_pd}')
        lines.append(row([ROWS[k], _fmt(s['mass_rmse_kg'], 2),
                          _fmt(s['front_axle_distance_rmse_m'], 4),
                          _fmt(s['mass_final_error_kg'], 2, True),
                          _fmt(s['front_axle_distance_final_error_m'], 4, True), counters]))
    for alg in ('reckf', 'ckf'):
        if paper_rmse and alg in paper_rmse and f'paper_{alg}' in scores:
            m, a = paper_rmse[alg]
            lines.append(row([f'published {alg.upper()}', f'{m:.2f}', f'{a:.4f}', '', '', '']))
    lines.append('not PD: updates whose Eq. (27) bracket was not positive definite '
                 '(the r = inf posterior taken)')
    return '\n'.join(lines)
