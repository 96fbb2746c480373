"""
Write and render a new terrain curve
====================================

A terrain curve is a table of the force one bladder should display against its
compression (``z_mm``, ``force_N``). Here: loose gravel, soft for the first 3 mm while the
stones settle, then stiff. We check it against the haptic workspace and let the
sliding-mode controller render it on the twin at 8 mm/s.
"""

# %%
import os
import tempfile
from pathlib import Path

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from pneuhaptic.control.smc import ForceController
from pneuhaptic.models.controller import ControllerModels
from pneuhaptic.models.workspace import Workspace
from pneuhaptic.sim.profiles import Profile
from pneuhaptic.sim.simulate import simulate
from pneuhaptic.terrain.curves import TerrainCurve

QUICK = os.environ.get("PNEUHAPTIC_QUICK") == "1"

z = np.arange(0.0, 20.01, 0.5)
force = np.where(z < 3.0, 8.0 * z, 24.0 + 14.0 * (z - 3.0))
path = Path(tempfile.mkdtemp()) / "gravel.csv"
pd.DataFrame({"z_mm": z, "force_N": force}).to_csv(path, index=False)
gravel = TerrainCurve.from_csv(path, name="gravel")

# %%
# Where does the curve leave the workspace of the paper's force model?

# %%
models = ControllerModels()  # the paper's eq. 4 and eqs. 6-7; use your identified ones
workspace = Workspace.from_model(models.force, supply_psi=models.allocation.supply_psig)
print(workspace.outside_ranges(gravel) or "inside the workspace throughout")

# %%
rate = 8.0
profile = Profile.afs_protocol(rate_mm_s=rate, cycles=1, hold_s=0.5 if QUICK else 1.0)
controller = ForceController(gravel, models=models).build(sample_rate_hz=1000.0)
run = simulate(profile, controller)
frame = run.to_frame()
inside = workspace.contains(frame["z_mm"], frame["force_des_N"]) & (frame["z_mm"] > 0.05)
err = (frame["force_N"] - frame["force_des_N"]).abs()[inside]
print(f"tracking error inside the workspace: mean {err.mean():.2f} N, std {err.std():.2f} N")

fig, ax = plt.subplots(figsize=(6, 4))
ax.fill_between(workspace.z_mm, workspace.force_min_n, workspace.force_max_n, color="#cfe8cf",
                label="workspace")
ax.plot(gravel.z_mm, gravel.force_n, "k-", label="gravel (desired)")
ax.plot(frame["z_mm"], frame["force_N"], color="tab:orange", lw=0.8, label=f"twin at {rate:g} mm/s")
ax.set(xlabel="compression z [mm]", ylabel="force F [N]")
ax.legend()

out = Path("plot_new_terrain_curve.png")
fig.savefig(out, dpi=120, bbox_inches="tight")
print(f"figure -> {out.resolve()}")
if matplotlib.get_backend().lower() not in ("agg", "pdf", "ps", "svg", "cairo", "template"):
    plt.show()
