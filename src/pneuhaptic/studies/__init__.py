"""Design studies: sweeps over the twin's parameters toward the paper's 10 Hz goal.

:mod:`~pneuhaptic.studies.levers` (what a lever changes), :mod:`~pneuhaptic.studies.spec`
(the sweep file), :mod:`~pneuhaptic.studies.evaluate` (one design through the paper's
procedures), :mod:`~pneuhaptic.studies.store` (the resumable Parquet dataset),
:mod:`~pneuhaptic.studies.runner` (local and Dask execution) and
:mod:`~pneuhaptic.studies.analysis` (baseline, Pareto front, designs reaching 10 Hz).
"""
