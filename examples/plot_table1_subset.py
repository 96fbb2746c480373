"""
A subset of Table 1
===================

The paper's evaluation (compress 20 mm at a rate, hold, release; error inside the
workspace) for two curves at two rates, with the sliding-mode controller and the paper's
gains. ``pneuhaptic evaluate`` and ``pneuhaptic reproduce`` run the whole table.
"""

# %%
import os
from pathlib import Path

import matplotlib
import matplotlib.pyplot as plt
import numpy as np

from pneuhaptic.report.tables import format_table1
from pneuhaptic.workflows.evaluate import evaluate, table1

QUICK = os.environ.get("PNEUHAPTIC_QUICK") == "1"
results = evaluate(("C1", "C3"), (2.0, 20.0) if not QUICK else (20.0,), cycles=1 if QUICK else 3)
table = table1(results)
print(format_table1(table))

# %%
# Mean tracking error per curve and rate (bars) with its standard deviation (whiskers).

# %%
fig, ax = plt.subplots(figsize=(6, 3.5))
curves = list(table)
rates = sorted({r for c in curves for r in table[c]}, key=float)
width = 0.8 / len(rates)
for k, rate in enumerate(rates):
    x = np.arange(len(curves)) + (k - (len(rates) - 1) / 2) * width
    mean = [table[c][rate]["mean_N"] for c in curves]
    std = [table[c][rate]["std_N"] for c in curves]
    ax.bar(x, mean, width, yerr=std, capsize=3, label=f"{rate} mm/s")
ax.set_xticks(np.arange(len(curves)), curves)
ax.set(xlabel="terrain curve", ylabel="tracking error inside the workspace [N]",
       title="smc (designed from the paper's models) on the default twin")
ax.legend(title="compression rate")

out = Path("plot_table1_subset.png")
fig.savefig(out, dpi=120, bbox_inches="tight")
print(f"figure -> {out.resolve()}")
if matplotlib.get_backend().lower() not in ("agg", "pdf", "ps", "svg", "cairo", "template"):
    plt.show()
