"""What the shoe's controllers know: eq. 4 identified from the twin's bench force test.

Every bladder of the shoe is the same twin, so one force test (the paper's procedure,
quick protocol, run on the twin like a user's bench) identifies eq. 4 for all of them
(:class:`~pneuhaptic.ident.force.PolynomialForceModel` on the log's measured channels);
the controllers never see the twin's parameters. The fit is cached on disk by a hash of
the twin's parameters (a 20 s bench run otherwise): ``<loop cache>/shoe_force_<hash>.json``.
The other models (volume and area bounds, flow maps) are the paper's identified values
(:class:`~pneuhaptic.models.controller.ControllerModels` defaults).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import warnings

from .. import __version__
from ..errors import PneuhapticWarning
from ..ident.force import PolynomialForceModel
from ..models.controller import ControllerModels
from ..models.force import ForceModel
from ..procedures import catalog as pr
from ..sim.loops import cache_dir
from ..sim.params import TwinParams


def _key(params: TwinParams) -> str:
    text = json.dumps(params.to_dict(), sort_keys=True, default=str) + __version__
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def identify_force(params: TwinParams, *, cache: bool = True) -> ForceModel:
    """Eq. 4 fitted to a quick bench force test of the twin (cached by parameters).

    Parameters
    ----------
    params : TwinParams
        The twin the bench runs.
    cache : bool
        Reuse (and write) the cached fit.

    Returns
    -------
    ForceModel
        The fitted model (``PolynomialForceModel().fit(...).model_``).
    """
    path = cache_dir() / f"shoe_force_{_key(params)}.json"
    if cache and path.exists():
        return ForceModel.load(path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PneuhapticWarning)
        log = pr.force_test(params, quick=True)
        f = log.frame
        model = PolynomialForceModel().fit(f["z_mm"], f["pressure_psi"], f["force_N"],
                                           source="shoe bench force test").model_
    if cache:
        model.save(path)
    return model


def shoe_models(params: TwinParams, *, cache: bool = True) -> ControllerModels:
    """The controllers' models: the identified eq. 4 and the paper's other models.

    Parameters
    ----------
    params : TwinParams
    cache : bool
        Reuse the cached force fit.

    Returns
    -------
    ControllerModels
    """
    base = ControllerModels()
    alloc = dataclasses.replace(base.allocation, supply_psig=params.environment.supply_psig,
                                atmosphere_psia=params.environment.atmosphere_psia)
    return dataclasses.replace(base, force=identify_force(params, cache=cache), allocation=alloc)


__all__ = ["identify_force", "shoe_models"]
