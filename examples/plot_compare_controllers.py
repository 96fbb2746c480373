"""
Compare controllers
===================

The force controllers of ``pneuhaptic evaluate --controller NAME`` on C3 at 8 mm/s, with the
same identified models (here the paper's own): ``smc-paper`` (the paper's law and gains),
``smc`` (the sound sliding mode, gains from the design procedure) and ``pd`` (the PD
baseline, tuned by the same procedure). Each is built from the same keyword arguments the
CLI uses (:func:`pneuhaptic.workflows.controllers.controller_kwargs`), so the names mean
here what they mean on the command line, and the errors printed are the ones
``pneuhaptic evaluate --controller NAME --curves C3 --rates 8 --cycles 1`` prints (checked
for the quick mode's one cycle). ``ForceController(law="smc")`` alone is the sliding-mode
*law* with the class's default gains (the sound rho, no capacity clip), neither of the
CLI's two SMCs: name controllers as the CLI does.
"""

# %%
import os
from pathlib import Path

import matplotlib
import matplotlib.pyplot as plt

from pneuhaptic.control.smc import ForceController
from pneuhaptic.models.controller import ControllerModels
from pneuhaptic.models.workspace import Workspace
from pneuhaptic.sim.params import TwinParams
from pneuhaptic.sim.profiles import Profile
from pneuhaptic.sim.simulate import simulate
from pneuhaptic.terrain.curves import get_curve
from pneuhaptic.workflows.controllers import controller_kwargs, default_config

QUICK = os.environ.get("PNEUHAPTIC_QUICK") == "1"
curve, rate = get_curve("C3"), 8.0
models = ControllerModels()
workspace = Workspace.from_model(models.force)
profile = Profile.afs_protocol(rate_mm_s=rate, cycles=1 if QUICK else 3)
config = default_config(models, TwinParams(), [curve])  # what evaluate designs without ctrl.toml

fig, ax = plt.subplots(figsize=(7, 4))
for name in ("smc-paper", "smc", "pd"):
    kwargs = controller_kwargs(name, curve.name, rate, config)
    ctrl = ForceController(curve, models=models, **kwargs)
    frame = simulate(profile, ctrl.build(1000.0)).to_frame()
    inside = workspace.contains(frame["z_mm"], frame["force_des_N"]) & (frame["z_mm"] > 0.05)
    err = (frame["force_N"] - frame["force_des_N"]).abs()[inside]
    print(f"{name:>9}: mean {err.mean():.2f} N, std {err.std():.2f} N over {int(inside.sum())} samples "
          "inside the workspace")
    ax.plot(frame["time_s"], frame["force_N"], lw=0.8, label=f"{name} (twin)")
ax.plot(frame["time_s"], frame["force_des_N"], "k--", lw=0.8, label="desired (C3)")
ax.set(xlabel="time [s]", ylabel="force [N]", title=f"C3 at {rate:g} mm/s on the default twin")
ax.legend()

out = Path("plot_compare_controllers.png")
fig.savefig(out, dpi=120, bbox_inches="tight")
print(f"figure -> {out.resolve()}")
if matplotlib.get_backend().lower() not in ("agg", "pdf", "ps", "svg", "cairo", "template"):
    plt.show()
