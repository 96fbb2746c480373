"""``walk``: the shoe's experiment, every variant on one terrain, and its metrics.

Identifies eq. 4 from a bench force test of the twin (cached), runs the shoe (estimated
force, heel pulse), the same without the pulse, the idealised load-cell shoe and the
reference foot on the real terrain, all on the same gait, and computes
:func:`pneuhaptic.shoe.metrics.shoe_metrics`. The simulation time (without the one-off
identification and compilation) is returned with the result.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

from ..sim.params import TwinParams
from .config import ShoeConfig
from .config_file import load_config
from .identify import shoe_models
from .metrics import shoe_metrics
from .run import VARIANTS, ShoeRun, shoe_twin, simulate_shoe
from .terrain import ZoneTerrain, parse_terrain


@dataclass
class WalkResult:
    """The variants' runs and the metrics.

    Attributes
    ----------
    cfg : ShoeConfig
    terrain : ZoneTerrain
    runs : dict of str to ShoeRun
        Variant -> run.
    metrics : dict
        :func:`~pneuhaptic.shoe.metrics.shoe_metrics`.
    seconds : dict
        Variant -> wall time of its simulation [s].
    """

    cfg: ShoeConfig
    terrain: ZoneTerrain
    runs: dict[str, ShoeRun]
    metrics: dict[str, Any]
    seconds: dict[str, float] = field(default_factory=dict)


def walk(terrain: str = "concrete", *, n_steps: int = 10, params: TwinParams | None = None,
         cfg: ShoeConfig | None = None, variants: tuple[str, ...] = VARIANTS, seed: int = 0,
         cache: bool = True) -> WalkResult:
    """Walk the shoe and the reference foot over ``terrain`` and measure.

    Parameters
    ----------
    terrain : str
        Terrain spec (:func:`~pneuhaptic.shoe.terrain.parse_terrain`).
    n_steps : int
        Steps of the walker.
    params : TwinParams, optional
        Every bladder's twin (default: the calibrated bench).
    cfg : ShoeConfig, optional
        The shoe (default: the shipped configuration).
    variants : tuple of str
        Variants to run; ``shoe`` and ``reference`` are always run.
    seed : int
        Sensor noise seed.
    cache : bool
        Reuse the cached eq. 4 identification.

    Returns
    -------
    WalkResult
    """
    params = TwinParams() if params is None else params
    cfg = load_config() if cfg is None else cfg
    zt = parse_terrain(terrain, cfg)
    models = shoe_models(params, cache=cache)
    todo = ["reference", "shoe", *[v for v in variants if v not in ("reference", "shoe")]]
    runs, secs = {}, {}
    for v in todo:
        t0 = time.perf_counter()
        runs[v] = simulate_shoe(cfg, zt, n_steps=n_steps, variant=v, params=params,
                                models=models, seed=seed)
        secs[v] = time.perf_counter() - t0
    # the metrics see the bladders' twin as the shoe ran it (its own relief valves)
    return WalkResult(cfg, zt, runs, shoe_metrics(runs, cfg, zt, shoe_twin(cfg, params), n_steps),
                      secs)


__all__ = ["WalkResult", "walk"]
