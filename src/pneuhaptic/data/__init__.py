"""Data shipped with the package: a sample rig's bench logs to learn the workflow on.

The sample rig is *not* the default twin: it is a twin with its own parameters (a larger
bladder, stiffer valves; ``sample_rig/README.txt`` lists them), run through the paper's
procedures by ``tools/make_sample_rig.py`` and decimated, so identifying it gives a model
that differs from both the paper's and the default twin's, as a user's own rig would.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

SAMPLE_RIG_FILES: tuple[str, ...] = ("force.csv", "flow_out.csv", "flow_in.csv", "volume.csv",
                                     "sweep.csv")
"""The sample rig's logs: quasi-static force tests, outlet and inlet flow tests, a sealed
compression and a 40 Hz PWM pressure sweep."""

CALIBRATE_FILES: dict[str, str] = {"--force": "calibrate_force.parquet",
                                   "--volume": "calibrate_volume.parquet",
                                   "--flow-in": "calibrate_flow_in.parquet",
                                   "--flow-out": "calibrate_flow_out.parquet",
                                   "--sweep": "calibrate_sweep.parquet"}
"""The logs ``pneuhaptic calibrate`` reads, by flag: the same twin's quick protocols at its
1 kHz with the columns calibrate replays (regulated levels, segments, duty commands)."""


def sample_rig_dir() -> Path:
    """Folder with the sample rig's logs (:data:`SAMPLE_RIG_FILES`).

    Returns
    -------
    Path
        A directory inside the installed package.

    Examples
    --------
    >>> (sample_rig_dir() / "force.csv").exists()
    True
    """
    return Path(str(resources.files(__package__) / "sample_rig"))
