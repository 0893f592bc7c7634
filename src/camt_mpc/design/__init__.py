"""Offline observer design: Theorem 2 (39)-(42) with the SVD change of variables, the numpy
certificate of (41), and the epsilon of (45)-(46).

* :mod:`.svd` -- the change of variables (Ho and Lu, E9);
* :mod:`.certificate` -- scaled data and the true condition (41) in numpy;
* :mod:`.lmi39` -- the corrected LMI (39) in CVXPY, solved by Clarabel;
* :mod:`.theorem2` -- the design, the printed variant, the certification of given gains;
* :mod:`.epsilon` -- the decay-rate bound of the coupling constraint (50);
* :mod:`.results` -- :class:`ObserverDesign`, :class:`EpsilonResult`;
* :mod:`.report` -- the JSON report of ``camt-mpc design``.
"""

import sys
import types

from camt_mpc.design.certificate import ScaledModel, condition41, default_state_scale
from camt_mpc.design.epsilon import NORMALISATIONS, design_epsilon, epsilon_gevp, lower_lognorm
from camt_mpc.design.report import design_report
from camt_mpc.design.results import EpsilonResult, ObserverDesign
from camt_mpc.design.svd import output_svd, structured_x2, x2_bar
from camt_mpc.design.theorem2 import certify_observer_gains, theorem2, theorem2_printed
from camt_mpc.paper import NOTE_GAMMA

__all__ = ["NORMALISATIONS", "NOTE_GAMMA", "EpsilonResult", "ObserverDesign", "ScaledModel",
           "certify_observer_gains", "condition41", "default_state_scale", "design_epsilon",
           "design_report", "epsilon_gevp", "lower_lognorm", "output_svd", "structured_x2",
           "theorem2", "theorem2_printed", "x2_bar"]


class _CallableModule(types.ModuleType):
    """``camt_mpc.design`` is also the public call ``cm.design(config)``
    (:func:`camt_mpc.api.design`): a package attribute named like a subpackage is replaced by
    the subpackage when it is imported, so the subpackage itself is the callable."""

    def __call__(self, config=None, tol=None):
        """Run :func:`camt_mpc.api.design` (Theorem 2 gains and epsilon of a scenario).

        Parameters
        ----------
        config : ScenarioConfig, str or Path, optional
            The scenario; ``None``: the paper's vehicle and parameter box.
        tol : Tolerances, optional
            Numerical tolerances (``None``: the defaults).

        Returns
        -------
        ObserverDesign
            The certified gains and epsilon.
        """
        from camt_mpc.api import design
        from camt_mpc.settings import DEFAULT_TOLERANCES

        return design(config, DEFAULT_TOLERANCES if tol is None else tol)


sys.modules[__name__].__class__ = _CallableModule
