"""
A subset of Table 1
===================

The paper's evaluation (compress 20 mm at a rate, hold, release; error inside the
workspace) for two curves at two rates, with the sliding-mode controller and the paper's
gains. ``pneuhaptic evaluate`` and ``pneuhaptic reproduce`` run the whole table.
"""

# %%
import os

from pneuhaptic.report.tables import format_table1
from pneuhaptic.workflows.evaluate import evaluate, table1

QUICK = os.environ.get("PNEUHAPTIC_QUICK") == "1"
results = evaluate(("C1", "C3"), (2.0, 20.0) if not QUICK else (20.0,), cycles=1 if QUICK else 3)
print(format_table1(table1(results)))
