"""
Compare controllers
===================

The sliding-mode controller (eqs. 10-13, the paper's gains) against the PD baseline on
C3 at 8 mm/s, with the same identified models (here the paper's own).
"""

# %%
import os

import matplotlib.pyplot as plt

from pneuhaptic.control.smc import ForceController, paper_gains
from pneuhaptic.models.controller import ControllerModels
from pneuhaptic.models.workspace import Workspace
from pneuhaptic.sim.profiles import Profile
from pneuhaptic.sim.simulate import simulate
from pneuhaptic.terrain.curves import get_curve

QUICK = os.environ.get("PNEUHAPTIC_QUICK") == "1"
curve, rate = get_curve("C3"), 8.0
models = ControllerModels()
workspace = Workspace.from_model(models.force)
profile = Profile.afs_protocol(rate_mm_s=rate, cycles=1 if QUICK else 3)
beta0, mu = paper_gains("C3", rate)

fig, ax = plt.subplots(figsize=(7, 4))
for law in ("smc", "pd"):
    ctrl = ForceController(curve, law=law, beta0_m3_s=beta0, mu_n=mu, models=models)
    frame = simulate(profile, ctrl.build(1000.0)).to_frame()
    inside = workspace.contains(frame["z_mm"], frame["force_des_N"]) & (frame["z_mm"] > 0.05)
    err = (frame["force_N"] - frame["force_des_N"]).abs()[inside]
    print(f"{law}: mean {err.mean():.2f} N, std {err.std():.2f} N over {int(inside.sum())} samples")
    ax.plot(frame["time_s"], frame["force_N"], lw=0.8, label=f"{law} measured")
ax.plot(frame["time_s"], frame["force_des_N"], "k--", lw=0.8, label="desired")
ax.set(xlabel="time [s]", ylabel="force [N]", title="C3 at 8 mm/s")
ax.legend()
