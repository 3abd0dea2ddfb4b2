"""Black-box identification: a record (u, y, dt) -> a modal model with standard errors.

This package imports nothing that knows MJCF, M, K or MuJoCo: it sees only the
samples and the name of the discrete map that made them.

Modules
-------
discrete   the integrators' exact one-step maps of a mode, and their inverses
recursion  lfilter: scipy's compiled filter, loaded without importing scipy.signal
subspace   the Hankel (shift-invariance) start
fit        variable projection, the order search, pruning and uncertainty
damped     the damped identifier
"""

from physzeros.identify.fit import PRECISION_FLOOR, Identification, OrderTrial, RejectedMode, identify

__all__ = ["Identification", "OrderTrial", "RejectedMode", "identify", "PRECISION_FLOOR"]
