r"""Fault detection of the force controller: frozen readings, the latch, and detection times.

The checks, all in the controller's step kernel (:mod:`.force_step`), act on readings and
commands only:

* validity (NaN, inf, out of range) and staleness (:mod:`.safeguards`);
* frozen readings (this module): a load cell or pressure sensor whose noise exceeds its
  resolution never repeats one value for long. A healthy reading repeats its previous
  value with probability ``p1 ~ q / (2 sqrt(pi) sigma)`` (q the resolution, sigma the
  noise: 0.056 for the load cell, 0.5 N / 0.1 N; 0.17 for the pressure sensor,
  0.01 psi / 0.006 psi), so ``FROZEN_SAMPLES`` (30) equal readings in a row happen with
  probability below 1e-22 per sample: a stuck sensor (:data:`.signals.ST_IMPLAUSIBLE`).
  The check arms once a reading has proved noisy (over 10 % of its samples reverse the
  direction of its last change), so a noise-free twin is never flagged;
  ``frozen_samples = 0`` turns it off;
* force against the force model at the measured pressure (:mod:`.safeguards`,
  ``ST_IMPLAUSIBLE``): ``|F - F_model| > tol + frac |F_model|`` (20 N + 15 %) for 50 ms;
* pressure against the mass balance of the commanded valves (:mod:`.mass_balance`,
  :data:`~pneuhaptic.control.mass_balance.ST_MASS_BALANCE`);
* the latch (this module): a safe state entered ``latch_entries`` (3) times within
  ``latch_window_s`` (10 s) is latched (:data:`ST_LATCHED`): the valves stay in the safe
  state, whatever the readings, until the host resets it (:func:`reset_latch`, which
  clears the ``latched`` field of the controller's state). A transient fault enters the
  safe state once and the controller resumes; a permanent or intermittent one latches.

Detection times (:data:`DETECTION_TIMES`; 1 kHz, 40 Hz PWM, T = 25 ms; faults injected
half-way into the compression for 1 s; measured by ``tests/test_detection.py`` on C1 and C3
at 8 and 20 mm/s; drifts at 200 N/s and 10 psi/s)::

    ==================== ============================== ========= ==================
    fault kind           detected by                    stated    measured
    ==================== ============================== ========= ==================
    force_dropout        invalid reading                1 ms      0 (its own sample)
    pressure_dropout     invalid reading                1 ms      0
    stale                age above 10 ms                11 ms     10 ms
    force_stuck          frozen reading                 31 ms     30 ms
    pressure_stuck       frozen reading                 31 ms     30 ms
    force_drift          force model                    0.55 s    0.18-0.33 s
    pressure_drift       mass balance / force model     0.75 s    0.37-0.66 s
    outlets_stuck_open   mass balance                   0.4 s     0.18-0.35 s
    outlets_stuck_closed mass balance, venting cmd     (C3 0.25) C3 0.2-0.23, C1 no
    supply_loss          mass balance, inflating        (C3 0.25) C3 0.15-0.2, release
    power_loss           mass balance                   (C3 0.35) C3 0.23-0.33, C1 no
    inlet_stuck_open     mass balance, below supply     (C3 0.35) C3 0.15-0.3, C1 no
    inlet_stuck_closed   mass balance, when inflating   (0.7 s)   release 0.15-0.63
    leak                 mass balance, past uncertainty --        holds 0.1-0.7 s
    force_noise          not a fault (filter, dead      --        never
                         zone)
    pressure_noise       not a fault (allowance)        --        never in compression
    relief_stuck_closed  latent: no software check      --        never
    relief_reduced       latent: no software check      --        never
    ==================== ============================== ========= ==================

The mass-balance time of a drift at rate r [Pa/s] with the valves agreeing (e.g. a hold):
the window sum grows by ``r T`` per period towards ``r T / (1 - lambda)``, so it passes
``eps`` after ``m = ceil(ln(1 - eps (1 - lambda) / (r T)) / ln(lambda))`` periods and is
flagged at the ``persist``-th such period: ``t = (m + persist - 1) T``, within one period
of phase (1 psi/s: 175 ms, 2 psi/s: 100 ms, >= 5 psi/s: 50 ms).
Below ``r_min = eps (1 - lambda) / T`` (0.5 psi/s) it never passes and the force model
catches the offset ``r t`` once ``r t dF/dP > tol + frac |F|``. An offset step ``d`` is
flagged after ``persist`` periods if ``d lambda^persist > eps`` (0.15 psi), else by the
force model if ``d dF/dP > tol + frac |F|`` (50 ms). A load-cell drift: :func:`force_drift_time`.
"""

from __future__ import annotations

import math

import numpy as np

from ..jit import njit
from ..layout import Layout

FROZEN_SAMPLES = 30
"""Equal readings in a row that make a reading frozen [samples]."""
LIVE_SAMPLES = 2000.0
"""Time constant of the running fraction of reversing samples [samples]."""
LIVE_ARMED = 0.1
"""Fraction of samples reversing the direction of the last change above which a reading
counts as noisy, arming its check (the bench's sensors on the Table 1 runs: 0.17-0.64,
lowest at 20 mm/s; the same runs without noise: below 0.04). Armed 0.37 s into a run."""
LATCH_MAX = 8
"""Largest ``latch_entries`` the state can count."""

DETECT_PARAMS = Layout("DETECT_PARAMS", [
    ("frozen_samples", 1),   # equal readings in a row = stuck [samples]; 0 disables
    ("latch_entries", 1),    # safe-state entries that latch [-], 0 disables
    ("latch_window_s", 1)])  # within this time [s]
"""Parameters of the frozen-reading check and the latch."""
DP = DETECT_PARAMS.enum

DETECT_STATE = Layout("DETECT_STATE", [
    ("f_last", 1), ("f_same", 1),  # last force reading [N], repeats [samples]
    ("p_last", 1), ("p_same", 1),  # last pressure reading [Pa], repeats [samples]
    ("f_live", 1), ("p_live", 1),  # running fraction of samples that reverse [-]
    ("f_dir", 1), ("p_dir", 1),    # sign of the last change [-]
    ("in_safe", 1),                # 1 while the safe state was active at the last sample
    ("n_entries", 1),              # safe-state entries recorded [-]
    ("entry_t", LATCH_MAX),        # times of the last entries [s], a ring
    ("latched", 1)])               # 1: safe state latched until the host clears it
"""State of the frozen-reading check and the latch."""
DS = DETECT_STATE.enum


def pack_detection(frozen_samples: int = FROZEN_SAMPLES, latch_entries: int = 3,
                   latch_window_s: float = 10.0) -> np.ndarray:
    """Parameter array (layout :data:`DETECT_PARAMS`).

    Parameters
    ----------
    frozen_samples : int
        Equal readings in a row taken as a stuck sensor [samples]; 0 disables.
    latch_entries, latch_window_s : int, float
        Safe-state entries [-] (0 disables, at most :data:`LATCH_MAX`) within the window
        [s] that latch the safe state.

    Returns
    -------
    ndarray, shape (DETECT_PARAMS.size,)
    """
    if not 0 <= latch_entries <= LATCH_MAX:
        raise ValueError(f"latch_entries={latch_entries!r}: expected 0-{LATCH_MAX}")
    return DETECT_PARAMS.pack(frozen_samples=frozen_samples, latch_entries=latch_entries,
                              latch_window_s=latch_window_s)


def reset_latch(state: np.ndarray, base: int) -> None:
    """The host's reset: clear the latch and forget the recorded safe-state entries.

    Parameters
    ----------
    state, base : ndarray, int
        Controller state holding :data:`DETECT_STATE` at offset ``base`` (updated;
        ``FORCE_STATE.offset("detect")`` for the force controller).
    """
    state[base + DS.LATCHED] = 0.0
    state[base + DS.ENTRY_T: base + DS.ENTRY_T + LATCH_MAX] = -np.inf


@njit(cache=True, inline="always")
def frozen_count(x: float, last: float, count: float) -> float:
    """Consecutive samples for which ``x`` repeated its previous value exactly.

    Parameters
    ----------
    x : float
        This reading [any unit].
    last : float
        The previous reading [the same unit].
    count : float
        Repeats so far [samples].

    Returns
    -------
    float
        Updated repeat count [samples].
    """
    return count + 1.0 if x == last else 0.0


@njit(cache=True, inline="always")
def _frozen(x, st, i_last, i_same, i_live, i_dir, n):
    """One reading's check: repeats counted, armed once the reading has proved noisy."""
    d = x - st[i_last]
    reversed_ = 0.0
    if d != 0.0:
        sign = 1.0 if d > 0.0 else -1.0
        if sign == -st[i_dir]:
            reversed_ = 1.0
        st[i_dir] = sign
    st[i_live] += (reversed_ - st[i_live]) / LIVE_SAMPLES
    st[i_same] = frozen_count(x, st[i_last], st[i_same])
    st[i_last] = x
    return n > 0.0 and st[i_live] > LIVE_ARMED and st[i_same] >= n


@njit(cache=True, inline="always")
def frozen_readings(f: float, pg: float, prm: np.ndarray, base: int, st: np.ndarray,
                    sb: int) -> bool:
    """Update the repeat counters and tell whether the force or pressure reading is frozen.

    A reading's check is armed once more than :data:`LIVE_ARMED` of its samples reverse
    the direction of its last change (a running fraction over :data:`LIVE_SAMPLES`): a
    noisy sensor. A noise-free reading (a twin without noise) never arms it.

    Parameters
    ----------
    f : float
        Force reading [N].
    pg : float
        Gauge pressure reading [Pa].
    prm, base : ndarray, int
        Array holding :data:`DETECT_PARAMS` at offset ``base``.
    st, sb : ndarray, int
        Array holding :data:`DETECT_STATE` at offset ``sb`` (updated).

    Returns
    -------
    bool
    """
    n = prm[base + DP.FROZEN_SAMPLES]
    f_frozen = _frozen(f, st, sb + DS.F_LAST, sb + DS.F_SAME, sb + DS.F_LIVE, sb + DS.F_DIR, n)
    p_frozen = _frozen(pg, st, sb + DS.P_LAST, sb + DS.P_SAME, sb + DS.P_LIVE, sb + DS.P_DIR,
                       n)
    return f_frozen or p_frozen


@njit(cache=True, inline="always")
def latch_update(t: float, safe_now: bool, prm: np.ndarray, base: int, st: np.ndarray,
                 sb: int) -> bool:
    """Record a safe-state entry at ``t`` and tell whether the safe state is latched.

    Parameters
    ----------
    t : float
        Sample time [s].
    safe_now : bool
        Whether a safeguard asks for the safe state at this sample.
    prm, base : ndarray, int
        Array holding :data:`DETECT_PARAMS` at offset ``base``.
    st, sb : ndarray, int
        Array holding :data:`DETECT_STATE` at offset ``sb`` (updated).

    Returns
    -------
    bool
        True while latched.
    """
    n_latch = int(prm[base + DP.LATCH_ENTRIES])
    if safe_now and st[sb + DS.IN_SAFE] == 0.0 and n_latch > 0:
        k = int(st[sb + DS.N_ENTRIES])
        st[sb + DS.ENTRY_T + k % LATCH_MAX] = t
        k += 1
        st[sb + DS.N_ENTRIES] = k
        if k >= n_latch:
            first = st[sb + DS.ENTRY_T + (k - n_latch) % LATCH_MAX]
            if t - first <= prm[base + DP.LATCH_WINDOW_S]:
                st[sb + DS.LATCHED] = 1.0
    st[sb + DS.IN_SAFE] = 1.0 if safe_now else 0.0
    return st[sb + DS.LATCHED] == 1.0


def pressure_drift_time(rate_psi_s: float, *, period_s: float = 0.025,
                        window_periods: float = 8.0, eps_psi: float = 0.1,
                        persist_periods: int = 2) -> float:
    """Mass-balance detection time of a pressure drift with the valves agreeing [s].

    Parameters
    ----------
    rate_psi_s : float
        Drift rate [psi/s], either sign.
    period_s, window_periods : float
        PWM period T [s] and window W [periods].
    eps_psi, persist_periods : float, int
        Allowance per window [psi] and persistence [periods].

    Returns
    -------
    float
        ``(m + persist - 1) T`` [s] (module doc), without the up-to-one-period phase; inf
        below the smallest detectable rate ``eps (1 - lambda) / T``.
    """
    lam = 1.0 - 1.0 / window_periods
    step = abs(rate_psi_s) * period_s
    need = eps_psi * (1.0 - lam) / step if step > 0 else math.inf
    if need >= 1.0:
        return math.inf
    m = math.ceil(math.log(1.0 - need) / math.log(lam))
    return (m + persist_periods - 1) * period_s


def force_drift_time(rate_n_s: float, force_n: float, *, mismatch_n: float = 0.0,
                     tracking: bool = False, tolerance_n: float = 20.0, fraction: float = 0.15,
                     filter_hz: float = 40.0, persist_s: float = 0.05) -> float:
    """Force-model detection time of a load-cell drift in contact [s].

    The bias ``b = r t`` adds to the gap between the measured force and the force model,
    which already differs by the model's own mismatch ``m = F - F_model``; the gap passes
    the tolerance ``tol + frac |F_model|`` when ``|b + m| = tol + frac |F_model|``. Without
    the force loop acting on the bias F_model stays at ``F0``; with the loop tracking the
    biased reading the true force, and so ``F_model``, moves by ``-b``::

        |b| = (tol + frac F0 - sign(r) m) / (1 + sign(r) frac)   (tracking)
        |b| = (tol + frac F0 - sign(r) m)                          (not tracking)

    and ``t = |b| / |r| + 1 / (2 pi f_c) + persist``.

    Parameters
    ----------
    rate_n_s : float
        Drift rate r [N/s], either sign, non-zero.
    force_n : float
        Model force F0 at the operating point [N], >= 0.
    mismatch_n, tracking : float, bool
        The force model's own mismatch m = F - F_model there [N]; whether the force loop
        tracks the biased reading.
    tolerance_n, fraction : float
        Plausibility tolerance [N] and fraction [-].
    filter_hz, persist_s : float
        Force filter corner [Hz] (its time constant delays the filtered drift) and the
        plausibility persistence [s].

    Returns
    -------
    float
        Detection time [s].
    """
    sign = 1.0 if rate_n_s > 0 else -1.0
    bias = tolerance_n + fraction * abs(force_n) - sign * mismatch_n
    if tracking:
        bias /= 1.0 + sign * fraction
    return max(bias, 0.0) / abs(rate_n_s) + 1.0 / (2.0 * math.pi * filter_hz) + persist_s


DETECTION_TIMES: dict[str, tuple[float | None, str]] = {
    "force_dropout": (0.001, "invalid reading: the next sample"),
    "pressure_dropout": (0.001, "invalid reading: the next sample"),
    "stale": (0.011, "readings older than the 10 ms timeout, at the next sample"),
    "force_stuck": (0.031, "frozen reading: 30 equal samples (also at rest)"),
    "pressure_stuck": (0.031, "frozen reading: 30 equal samples (also at rest)"),
    "force_drift": (0.55, "force model: force_drift_time (at 200 N/s in contact)"),
    "pressure_drift": (0.75, "mass balance (pressure_drift_time, at rest) or, while the "
                       "valves vent, the force model (at 10 psi/s)"),
    "outlets_stuck_open": (0.4, "mass balance: less pressure than the commands allow"),
    "outlets_stuck_closed": (None, "mass balance once venting is commanded (C3: 0.25 s); on "
                             "C1 the controller asks for inflow (at the supply) and the "
                             "relief valve holds the pressure: nothing contradicts"),
    "supply_loss": (None, "mass balance once inflow is commanded below the supply (C3: "
                    "0.25 s, the release: 0.7 s); C1 in compression sits above the supply"),
    "power_loss": (None, "mass balance once the commands would move the pressure (C3: "
                   "0.35 s); the dump valve vents, as the controller does on C1"),
    "inlet_stuck_open": (None, "mass balance, only while the bladder is below the supply "
                         "(C3: 0.35 s); at or above it (C1 in compression) an open inlet "
                         "passes no flow or backflows like an extra vent"),
    "inlet_stuck_closed": (None, "mass balance, once inflow dominates the commands (the "
                           "release: 0.7 s); while the controller mostly vents a valve "
                           "stuck shut changes little"),
    "leak": (None, "mass balance, once the leak exceeds the uncertainty of the commanded "
             "flow (holds, inflation: 0.1-0.7 s for 1000-3000 Lohm); while venting it is "
             "an extra outflow within the uncertainty, and the force loop compensates it"),
    "relief_stuck_closed": (None, "latent: the software cannot see the relief valve"),
    "relief_reduced": (None, "latent: the software cannot see the relief valve's capacity"),
    "force_noise": (None, "not a fault to the controller: the 40 Hz filter and the dead zone "
                    "absorb it"),
    "pressure_noise": (None, "not a fault to the controller: within the mass balance's "
                       "allowance while the valves act"),
}
"""Fault kind (:data:`pneuhaptic.sim.faults.KINDS`) -> (stated detection time [s] or None
when not guaranteed, how it is detected or why not), for faults injected in compression
on C1 and C3 at 8 and 20 mm/s (drifts at 200 N/s and 10 psi/s; ``tests/test_detection.py``)."""
