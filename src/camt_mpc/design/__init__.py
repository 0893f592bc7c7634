"""Offline observer design: Theorem 2 (39)-(42) with the SVD change of variables, the numpy
certificate of (41), and the epsilon of (45)-(46)."""

from camt_mpc.design.theorem2 import *  # noqa: F401,F403
from camt_mpc.design.theorem2 import (  # noqa: F401
    _certificate,
    _Scaled,
)
