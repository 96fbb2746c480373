"""The PD baseline law: ``Q_des = -(kp e + kd de/dt)``, the error rate filtered like the force."""

from __future__ import annotations

from ..jit import njit


@njit(cache=True, inline="always")
def pd_flow(e: float, edot: float, kp: float, kd: float) -> float:
    """Desired flow of the PD law.

    Parameters
    ----------
    e : float
        Force error F - F_des [N].
    edot : float
        Filtered error rate [N/s].
    kp : float
        Proportional gain [m^3/s per N].
    kd : float
        Derivative gain [m^3 per N].

    Returns
    -------
    float
        Desired flow [m^3/s], + into the bladder.
    """
    return -(kp * e + kd * edot)
