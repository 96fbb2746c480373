"""
Prototype a control law in plain Python
=======================================

Before writing a compiled kernel, try a law as an ordinary Python function: it receives
the measurement vector and fills the command vector (layouts in
``pneuhaptic.control.signals``), and the twin runs it through the same loop as the compiled
controllers. Here: a proportional force law on C1 with the paper's outlet/inlet maps.
"""

# %%
import os
from pathlib import Path

import matplotlib
import matplotlib.pyplot as plt
import numpy as np

from pneuhaptic.control.allocation import allocate, pack_allocation
from pneuhaptic.control.signals import C, M
from pneuhaptic.models.flow import AllocationParams
from pneuhaptic.models.workspace import Workspace
from pneuhaptic.sim.profiles import Profile
from pneuhaptic.sim.simulate import simulate_python
from pneuhaptic.terrain.curves import get_curve
from pneuhaptic.units import PA_PER_PSI, STANDARD_ATMOSPHERE_PSIA

QUICK = os.environ.get("PNEUHAPTIC_QUICK") == "1"
curve = get_curve("C1")
alloc = pack_allocation(AllocationParams())
p_atm = STANDARD_ATMOSPHERE_PSIA * PA_PER_PSI
gain_m3_s_per_n = 2e-6  # desired flow per newton of error


def proportional(t, meas, out):
    """Q_des = -k (F - F_des), allocated to the valves by the flow maps."""
    f_des = float(curve.force_at(meas[M.Z_M] * 1e3))
    q = -gain_m3_s_per_n * (meas[M.FORCE_N] - f_des)
    allocate(q, meas[M.PRESSURE_PA] + p_atm, alloc, 0, out)
    out[C.Q_DES_M3S] = q
    out[C.FORCE_DES_N] = f_des


profile = Profile.ramp(20.0, rate_mm_s=8.0 if not QUICK else 20.0)
frame = simulate_python(profile, proportional, name="proportional").to_frame()

# %%
# C1 (concrete) asks for more force than the bladder can give at the supply pressure
# beyond some compression: there it leaves the haptic workspace, and no law can track it.
# The error is therefore reported inside and outside the workspace separately.

# %%
workspace = Workspace.from_model(supply_psi=10.0)  # the paper's eq. 4 between 0 and 10 psi
err = np.abs(frame["force_N"] - frame["force_des_N"])
inside = workspace.contains(frame["z_mm"], frame["force_des_N"]) & (frame["z_mm"] > 1.0)
outside = ~workspace.contains(frame["z_mm"], frame["force_des_N"]) & (frame["z_mm"] > 1.0)
for leave in workspace.outside_ranges(curve):
    print(f"C1 leaves the workspace ({leave['side']} it) from z = {leave['from_mm']:.2f} to "
          f"{leave['to_mm']:.2f} mm")
print(f"mean |error| inside the workspace (z > 1 mm): {err[inside].mean():.1f} N over "
      f"{int(inside.sum())} samples")
if outside.any():
    print(f"mean |error| outside it, where C1 asks for more than 10 psi can give: "
          f"{err[outside].mean():.1f} N over {int(outside.sum())} samples")

fig, ax = plt.subplots(figsize=(6, 4))
ax.fill_between(workspace.z_mm, workspace.force_min_n, workspace.force_max_n, color="#cfe8cf",
                label="workspace (0-10 psi)")
ax.plot(frame["z_mm"], frame["force_des_N"], "k--", label="C1 desired")
ax.plot(frame["z_mm"], frame["force_N"], color="tab:orange", lw=0.8, label="proportional law (twin)")
ax.set(xlabel="compression z [mm]", ylabel="force [N]", title="A Python law on the default twin")
ax.legend()

out = Path("plot_python_prototype.png")
fig.savefig(out, dpi=120, bbox_inches="tight")
print(f"figure -> {out.resolve()}")
if matplotlib.get_backend().lower() not in ("agg", "pdf", "ps", "svg", "cairo", "template"):
    plt.show()
