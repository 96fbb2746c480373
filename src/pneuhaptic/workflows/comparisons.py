"""What each comparison with the paper is: a calibration target or a validation (issue #26).

A **calibration target** agrees by construction: a twin parameter was set or fitted so that
the twin gives the paper's number (``docs/twin.md``, "Calibration"; ``docs/validation.md``,
the provenance table). Its agreement checks the calibration, not the twin. A
**validation** is a number nothing was fitted to (Table 1, held out:
:mod:`pneuhaptic.paper.heldout`; the 10 and 25 Hz sweeps, predictions of the 40 Hz fit).

``results.json`` carries :func:`comparison_kinds` as ``comparison_kinds``, keyed like its
``paper`` section; the console table and the report label each row with :func:`kind_of`.
"""

from __future__ import annotations

CALIBRATION = "calibration target"
"""Agreement by construction."""
VALIDATION = "validation"
"""Nothing was fitted to it."""

_KINDS: dict[str, tuple[str, str]] = {
    "force_model": (CALIBRATION, "the twin's force law is eq. 4's coefficients plus a small z^3 P "
                                 "term; that term, the damping and the hysteresis were chosen so an "
                                 "eq. 4 fit to the twin's force test gives R^2 0.987 (paper 0.988)"),
    "flow_models": (CALIBRATION, "the valves' Lohm ratings are eqs. 6-7 at 100 % duty and their "
                                 "coil and armature times were fitted (tools/calibrate_valves.py) "
                                 "to eqs. 6-7's duties on the twin's 40 Hz flow tests"),
    "bandwidth.40": (CALIBRATION, "the sweep controller's phase margin (60 deg) and the valves' "
                                  "switching times were fitted to give Fig. 8's 7.3 Hz at 40 Hz PWM"),
    "bandwidth": (VALIDATION, "10 and 25 Hz PWM: predictions of the twin calibrated at 40 Hz"),
    "table1": (VALIDATION, "held out: no twin parameter, model or gain was fitted to Table 1"),
}


def comparison_kinds() -> dict[str, dict[str, str]]:
    """The kind of each comparison with the paper, keyed like ``results.json``'s ``paper``.

    Returns
    -------
    dict
        ``{"force_model" | "flow_models" | "bandwidth.40" | "bandwidth" | "table1":
        {"kind": "calibration target" | "validation", "basis": why}}`` (``bandwidth``: the
        other PWM frequencies).

    Examples
    --------
    >>> comparison_kinds()["bandwidth.40"]["kind"]
    'calibration target'
    >>> comparison_kinds()["table1"]["kind"]
    'validation'
    """
    return {k: {"kind": kind, "basis": basis} for k, (kind, basis) in _KINDS.items()}


def kind_of(quantity: str) -> str:
    """The kind of a summary row, by the quantity's name (``report.tables.summary_rows``).

    Parameters
    ----------
    quantity : str
        E.g. ``"eq. 4 R^2"``, ``"eq. 7 (inlet) c"``, ``"40 Hz PWM: bandwidth [Hz]"``,
        ``"Table 1 C1 at 2 mm/s"``.

    Returns
    -------
    str
        :data:`CALIBRATION` or :data:`VALIDATION`.

    Examples
    --------
    >>> kind_of("40 Hz PWM: bandwidth [Hz]"), kind_of("25 Hz PWM: zeta"), kind_of("eq. 4 R^2")
    ('calibration target', 'validation', 'calibration target')
    """
    if quantity.startswith("eq. 4"):
        return _KINDS["force_model"][0]
    if quantity.startswith(("eq. 6", "eq. 7")):
        return _KINDS["flow_models"][0]
    if quantity.startswith("40 Hz PWM"):
        return _KINDS["bandwidth.40"][0]
    if "Hz PWM" in quantity:
        return _KINDS["bandwidth"][0]
    return _KINDS["table1"][0]


__all__ = ["CALIBRATION", "VALIDATION", "comparison_kinds", "kind_of"]
