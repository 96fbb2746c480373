"""The device side of the protocol in Python: the reference of ``csrc/pneuhaptic_device.c``.

:class:`DeviceCore` does, line for line, what the C device does (the tests feed both the
same bytes at the same device times and compare every output byte): it parses host
frames, answers HELLO with CAPS, accepts a DUTY only when it is intact (CRC), newer than
the last one (sequence number), fresh (it answers a sensor frame at most the heartbeat
timeout old) and in range, and at each tick decides the valves on its own:

* no accepted DUTY for longer than the heartbeat timeout (or none yet): **vent** (inlet
  shut, outlets fully open), status ``DEV_HEARTBEAT_TIMEOUT | DEV_SAFE``;
* pressure reading at or above the limit: vent until it is the release margin below
  (``DEV_PRESSURE_LIMIT | DEV_SAFE``); no valid pressure reading: inlet shut;
* otherwise the host's last duties.

All arithmetic is on integers in wire units (:mod:`pneuhaptic.device.protocol`); device time is a uint32 in
microseconds and differences are taken modulo 2^32, as on a microcontroller.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..control.actuator import ACTUATOR, default_actuator
from ..units import PA_PER_PSI
from . import protocol as pr

_ACT = default_actuator()
WATCHDOG_TIMEOUT_US = int(round(float(_ACT[ACTUATOR.offset("watchdog_timeout_s")]) * 1e6))
"""The heartbeat timeout [us]: the actuator layer's watchdog timeout (10 ms)."""
HARD_LIMIT_PA = int(round(float(_ACT[ACTUATOR.offset("p_hard_pa")])))
"""The device's pressure limit [Pa gauge]: the actuator layer's hard limit (12 psig)."""
RELEASE_MARGIN_PA = int(round(float(_ACT[ACTUATOR.offset("release_margin_pa")])))
"""The limit's vent ends this far below it [Pa] (0.5 psi)."""
assert abs(HARD_LIMIT_PA - 12.0 * PA_PER_PSI) < 1.0


@dataclass(frozen=True)
class DeviceConfig:
    """The device's settings (its CAPS answer).

    Attributes
    ----------
    heartbeat_timeout_us : int
        Vent when no duty frame was accepted for longer than this [us].
    pressure_limit_pa : int
        Vent at or above this gauge pressure reading [Pa].
    release_margin_pa : int
        ... until the reading is this far below the limit [Pa].
    sample_rate_hz : int
        Sensor frames per second [Hz].
    caps : int
        Capability bits (``CAP_*``).
    n_valves : int
        Duty channels (inlet, outlets) [-].
    """

    heartbeat_timeout_us: int = WATCHDOG_TIMEOUT_US
    pressure_limit_pa: int = HARD_LIMIT_PA
    release_margin_pa: int = RELEASE_MARGIN_PA
    sample_rate_hz: int = 1000
    caps: int = (pr.CAP_Z | pr.CAP_FORCE | pr.CAP_PRESSURE | pr.CAP_FLOW | pr.CAP_PRESSURE_LIMIT
                 | pr.CAP_HEARTBEAT)
    n_valves: int = 2


@dataclass
class Sensors:
    """One sample of the device's sensors in wire units.

    Attributes
    ----------
    z_um : int
        Compression [um].
    force_mn : int
        Force [mN].
    pressure_pa : int
        Gauge pressure [Pa].
    flow_mslpm : int
        Flow [mSLPM].
    valid : int
        ``VALID_*`` bits of the readings that are present.
    """

    z_um: int = 0
    force_mn: int = 0
    pressure_pa: int = 0
    flow_mslpm: int = 0
    valid: int = 0


@dataclass
class DeviceCore:
    """The device's protocol and safety state (see the module docstring).

    Parameters
    ----------
    config : DeviceConfig
        Limits and timeouts.

    Attributes
    ----------
    connected : bool
        A HELLO with this protocol version was accepted.
    bad_version : bool
        The last HELLO asked for another version.
    have_duty : bool
        A duty frame was accepted since the last HELLO.
    t_duty_us : int
        Device time of the last accepted duty frame [us].
    limiting : bool
        The pressure limit is venting.
    tx_seq : int
        Sequence number of the next frame sent.
    duty_in, duty_out : int
        The host's last accepted duties [0.01 %].
    valve_in, valve_out : int
        The duties applied at the last tick [0.01 %].
    status : int
        ``DEV_*`` bits of the last tick.
    duty_seq : int
        Sequence number of the last accepted duty frame.
    errors : dict
        Rejected host frames by reason: ``frame`` (COBS/CRC/length/type), ``seq`` (not
        newer), ``stale`` (answers a sensor frame older than the timeout), ``range`` (duty
        above 100 %), ``state`` (a duty before the handshake).
    _buf : bytearray
        Received bytes of the frame in progress (internal).
    _overflow : bool
        The frame in progress overflowed the buffer (internal).
    """

    config: DeviceConfig = field(default_factory=DeviceConfig)
    connected: bool = False
    bad_version: bool = False
    have_duty: bool = False
    t_duty_us: int = 0
    duty_in: int = 0
    duty_out: int = 0
    duty_seq: int = 0
    limiting: bool = False
    tx_seq: int = 0
    valve_in: int = 0
    valve_out: int = pr.DUTY_FULL
    status: int = 0
    errors: dict[str, int] = field(default_factory=lambda: dict.fromkeys(
        ("frame", "seq", "stale", "range", "state"), 0))
    _buf: bytearray = field(default_factory=bytearray)
    _overflow: bool = False

    @property
    def rx_errors(self) -> int:
        """All rejected host frames (as sent in sensor frames, modulo 2^16)."""
        return sum(self.errors.values()) & 0xFFFF

    def rx(self, data: bytes, now_us: int) -> bytes:
        """Take received bytes at device time ``now_us``; return the bytes to send (CAPS).

        Parameters
        ----------
        data : bytes
            Received bytes.
        now_us : int
            Device time [us] (uint32).

        Returns
        -------
        bytes
            Answers to send (empty unless a HELLO arrived).
        """
        out = b""
        for b in data:
            if b != 0:
                if len(self._buf) < pr.MAX_FRAME + 2:
                    self._buf.append(b)
                else:
                    self._overflow = True
                continue
            if self._buf or self._overflow:
                if self._overflow:
                    self.errors["frame"] += 1
                else:
                    out += self._frame(bytes(self._buf), now_us & 0xFFFFFFFF)
            self._buf.clear()
            self._overflow = False
        return out

    def _frame(self, chunk: bytes, now: int) -> bytes:
        try:
            kind, seq, f = pr.decode(chunk)
        except pr.FrameError:
            self.errors["frame"] += 1
            return b""
        if kind == pr.HELLO:
            self.connected = f["version"] == pr.PROTOCOL_VERSION
            self.bad_version = not self.connected
            self.have_duty = False
            c = self.config
            reply = pr.encode(pr.CAPS, self.tx_seq, version=pr.PROTOCOL_VERSION,
                              n_valves=c.n_valves, sample_rate_hz=c.sample_rate_hz,
                              heartbeat_timeout_us=c.heartbeat_timeout_us,
                              pressure_limit_pa=c.pressure_limit_pa,
                              release_margin_pa=c.release_margin_pa, caps=c.caps)
            self.tx_seq = (self.tx_seq + 1) & 0xFFFF
            return reply
        if kind != pr.DUTY:
            self.errors["frame"] += 1
        elif not self.connected:
            self.errors["state"] += 1
        elif self.have_duty and not pr.seq_newer(seq, self.duty_seq):
            self.errors["seq"] += 1
        elif ((now - f["echo_time_us"]) & 0xFFFFFFFF) > self.config.heartbeat_timeout_us:
            self.errors["stale"] += 1
        elif f["duty_in"] > pr.DUTY_FULL or f["duty_out"] > pr.DUTY_FULL:
            self.errors["range"] += 1
        else:
            self.have_duty, self.t_duty_us, self.duty_seq = True, now, seq
            self.duty_in, self.duty_out = f["duty_in"], f["duty_out"]
        return b""

    def tick(self, now_us: int, s: Sensors) -> bytes:
        """Decide the valves at device time ``now_us`` and return the sensor frame to send.

        Parameters
        ----------
        now_us : int
            Device time [us] (uint32).
        s : Sensors
            This sample's readings.

        Returns
        -------
        bytes
            The sensor frame; the valves are in :attr:`valve_in`, :attr:`valve_out`.
        """
        now = now_us & 0xFFFFFFFF
        c = self.config
        status = pr.DEV_CONNECTED if self.connected else 0
        if self.bad_version:
            status |= pr.DEV_BAD_VERSION
        hb_ok = (self.connected and self.have_duty
                 and ((now - self.t_duty_us) & 0xFFFFFFFF) <= c.heartbeat_timeout_us)
        if hb_ok:
            vin, vout = self.duty_in, self.duty_out
        else:
            vin, vout = 0, pr.DUTY_FULL
            status |= pr.DEV_HEARTBEAT_TIMEOUT | pr.DEV_SAFE
        if s.valid & pr.VALID_PRESSURE:
            if s.pressure_pa >= c.pressure_limit_pa:
                self.limiting = True
            elif self.limiting and s.pressure_pa < c.pressure_limit_pa - c.release_margin_pa:
                self.limiting = False
        else:
            vin = 0
            status |= pr.DEV_NO_PRESSURE
        if self.limiting:
            vin, vout = 0, pr.DUTY_FULL
            status |= pr.DEV_PRESSURE_LIMIT | pr.DEV_SAFE
        self.valve_in, self.valve_out, self.status = vin, vout, status
        frame = pr.encode(pr.SENSOR, self.tx_seq, time_us=now, z_um=s.z_um, force_mn=s.force_mn,
                          pressure_pa=s.pressure_pa, flow_mslpm=s.flow_mslpm, valid=s.valid,
                          status=status, duty_seq=self.duty_seq, rx_errors=self.rx_errors,
                          duty_in=vin, duty_out=vout)
        self.tx_seq = (self.tx_seq + 1) & 0xFFFF
        return frame

