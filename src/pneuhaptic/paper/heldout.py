"""HELD OUT: the paper's closed-loop results, the check the twin is validated against.

Only ``pneuhaptic.workflows`` and ``pneuhaptic.report`` may import this module (the
import contract in ``pyproject.toml`` enforces it): no twin parameter, estimator or
controller may be tuned to these numbers.
"""

from __future__ import annotations

TABLE1: dict[str, dict[str, tuple[float, float]]] = {
    "C1": {"2": (2.5, 2.1), "4": (3.2, 2.3), "8": (8.0, 7.5), "20": (22.3, 21.0)},
    "C2": {"2": (2.7, 2.3), "4": (3.0, 2.8), "8": (6.8, 5.8), "20": (14.4, 10.2)},
    "C3": {"2": (2.1, 2.0), "4": (2.2, 1.8), "8": (3.6, 3.3), "20": (8.6, 6.4)},
    "C4": {"2": (4.8, 4.4), "4": (5.4, 4.1), "8": (10.0, 8.9), "20": (35.5, 34.1)},
}
"""Table 1: (mean, std) of ``|F - F_des|`` [N] by curve and rate [mm/s]."""


def table1_json() -> dict[str, dict[str, dict[str, float]]]:
    """Table 1 as ``{"C1": {"2": {"mean_N": 2.5, "std_N": 2.1}, ...}, ...}``.

    Returns
    -------
    dict
    """
    return {c: {r: {"mean_N": m, "std_N": s} for r, (m, s) in row.items()}
            for c, row in TABLE1.items()}
