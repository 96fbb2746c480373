"""
Identify a rig from its logs
============================

The package ships the bench logs of a sample rig (a bladder that is *not* the default
twin). This example identifies the paper's models from them, as you would from your own
rig's CSV or MAT files: the force polynomial (eq. 4), the outlet and inlet duty maps
(eqs. 6-7), the volume, and the closed-loop bandwidth (eq. 8), then gathers them into
the models a force controller uses.
"""

# %%
from pathlib import Path

import matplotlib
import matplotlib.pyplot as plt
import numpy as np

from pneuhaptic import BenchLog, paper
from pneuhaptic.data import sample_rig_dir
from pneuhaptic.ident.flow import PowerFlowModel
from pneuhaptic.ident.force import PolynomialForceModel
from pneuhaptic.ident.sweep import SecondOrderFit
from pneuhaptic.ident.volume import VolumeModel
from pneuhaptic.io.logs import read_log
from pneuhaptic.models.controller import ControllerModels
from pneuhaptic.models.flow import AllocationParams

rig = sample_rig_dir()

# %%
# Force model (eq. 4)
# -------------------
# Quasi-static compressions at regulated pressures: columns ``z_mm``, ``pressure_psi``
# (gauge), ``force_N``. A :class:`~pneuhaptic.io.benchlog.BenchLog` keeps the log's units,
# sample rate, experiment and file; every estimator's ``fit_log`` takes it (or a path, or a
# DataFrame).

# %%
force_log = BenchLog.read(rig / "force.csv", experiment="force")
print(force_log)
force = PolynomialForceModel().fit_log(force_log).model_
for name, value in force.coefficients.items():
    print(f"{name:>4}: {value:9.4g}   (paper {paper.EQ4_COEFFICIENTS[name]:9.4g})")
print(f"R^2 = {force.r2:.4f} (paper {paper.EQ4_R2})")

# %%
# Flow maps (eqs. 6-7) and volume
# -------------------------------

# %%
outlet = PowerFlowModel("out").fit(BenchLog.read(rig / "flow_out.csv", experiment="flow"))
inlet = PowerFlowModel("in").fit(BenchLog.read(rig / "flow_in.csv", experiment="flow"))
print(f"outlet: DC = {outlet.a_:.0f} L^-{outlet.b_:.3f} + {outlet.c_:.1f} %")
print(f"inlet:  DC = {inlet.a_:.0f} L^-{inlet.b_:.3f} + {inlet.c_:.1f} %")
sealed = read_log(rig / "volume.csv", required=["z_mm", "pressure_psi"])
volume = VolumeModel(force_model=force).fit(sealed["z_mm"], sealed["pressure_psi"]).model_
print(volume)

# %%
# Bandwidth (eq. 8)
# -----------------

# %%
sweep = read_log(rig / "sweep.csv", required=["time_s", "pressure_des_psi", "pressure_psi"])
fit = SecondOrderFit().fit(sweep["time_s"], sweep["pressure_des_psi"], sweep["pressure_psi"])
print(f"zeta = {fit.zeta_:.2f}, omega_n = {fit.wn_rad_s_:.1f} rad/s, "
      f"bandwidth = {fit.bandwidth_hz_:.2f} Hz (paper at 40 Hz PWM: 7.3 Hz)")

# %%
# Models for the controller, and Fig. 5
# -------------------------------------

# %%
models = ControllerModels.from_identified(
    force, volume, AllocationParams(inlet=inlet.model_, outlet=outlet.model_))
print(f"V in [{models.v_min_m3 * 1e6:.1f}, {models.v_max_m3 * 1e6:.1f}] mL, "
      f"A_b,u = {models.area_max_m2 * 1e6:.0f} mm^2")

fig, ax = plt.subplots(figsize=(6, 4))
z = np.linspace(0, 20, 50)
for level in (0, 4, 8):
    rows = np.abs(force_log["pressure_psi"] - level) < 0.3
    ax.plot(force_log["z_mm"][rows], force_log["force_N"][rows], ".", ms=1, alpha=0.3)
    ax.plot(z, force.predict(z, np.full_like(z, level)), "k-", lw=1)
ax.set(xlabel="compression z [mm]", ylabel="force F [N]", title="Sample rig: eq. 4 fit")

out = Path("plot_identify_sample_rig.png")
fig.savefig(out, dpi=120, bbox_inches="tight")
print(f"figure -> {out.resolve()}")
if matplotlib.get_backend().lower() not in ("agg", "pdf", "ps", "svg", "cairo", "template"):
    plt.show()
