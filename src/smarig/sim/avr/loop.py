"""The real firmware in simavr, coupled to the plant model.

Coupling (see docs/firmware.md, "Harness"):

- the C harness integrates each wire's MOSFET on-time exactly, instruction by
  instruction (PWM compare value while the timer drives the pin, 0 or 1 while
  the firmware drives it as a plain output, so the measurement pulse's
  full-power heating is included);
- the ADC reads voltage tables computed from the plant: per tap channel one
  set with the MOSFET off and one with it on (three noisy draws each, one per
  conversion), plus displacement and load. The harness picks the set from the
  wire's MOSFET state at the moment each conversion starts, and stops the core
  when a conversion starts on tables older than ``stale_s``;
- at that stop (once per sample, when the firmware starts reading) the plant
  is stepped over the span since the previous stop with each wire's mean
  on-fraction, and the tables are recomputed. So the plant sees one step per
  sample period with the pulse folded into the duty, passed to the plant in
  equal sub-steps of at most ``plant_substep_s`` (5 ms): the plant's cooling
  branch converges only with short steps (docs/firmware.md, "Known limits").
"""

from __future__ import annotations

import logging
import math
from pathlib import Path

from smarig.sim.avr._lib import AvrSimError
from smarig.sim.avr.machine import F_CPU, RING, SMARIG_PINS, AvrMachine, PinMap, RunStop
from smarig.sim.firmware import PlantLike

log = logging.getLogger(__name__)


class FirmwareInTheLoop:
    """A firmware ELF on a simulated ATmega2560 wired to a plant.

    Parameters
    ----------
    plant : PlantLike
        The rig model; its wire count must match the firmware build.
    elf : str or Path
        Firmware ELF (see :func:`smarig.sim.avr.firmware.build_firmware`).
    stale_s : float, s
        Maximum age of the ADC tables when a conversion starts; longer than
        one sample's burst of readings (about 2.3 ms for two wires), shorter
        than the shortest sample period (10 ms).
    max_step_s : float, s
        Longest span between plant updates (used only when the firmware does
        not sample).
    plant_substep_s : float, s
        Each update is passed to the plant as equal steps no longer than this,
        at the span's mean duty: the plant's cooling branch is not converged
        at 50 ms steps (docs/firmware.md, "Known limits").
    pins : PinMap
        The firmware's pin map (default the smarig firmware's).

    Attributes
    ----------
    machine : AvrMachine
    plant : PlantLike
    plant_steps : int
        How many times the plant was updated.
    """

    def __init__(
        self,
        plant: PlantLike,
        elf: str | Path,
        stale_s: float = 5e-3,
        max_step_s: float = 0.2,
        plant_substep_s: float = 0.005,
        pins: PinMap = SMARIG_PINS,
    ) -> None:
        self.plant = plant
        self.machine = AvrMachine(elf, plant.n_wires, stale_s=stale_s, pins=pins)
        self._n = plant.n_wires
        self._plant_cycle = 0
        self._max_step = int(max_step_s * F_CPU)
        self._substep = plant_substep_s
        self.plant_steps = 0
        self._on_time_s = [0.0] * self._n
        self._refresh()

    def close(self) -> None:
        self.machine.close()

    @property
    def t_s(self) -> float:
        """Simulated time since power-up, s."""
        return self.machine.t_s

    @property
    def on_time_s(self) -> list[float]:
        """Total MOSFET on-time per wire since power-up, s (the plant is synced first)."""
        self.sync()
        return list(self._on_time_s)

    # ------------------------------------------------------------------
    def advance(self, dt_s: float, until_rx: int = 0) -> RunStop:
        """Run the firmware and the plant for ``dt_s`` seconds of simulated time.

        Parameters
        ----------
        dt_s : float, s
        until_rx : int
            Return early (:attr:`RunStop.TX`) once this many device bytes are
            waiting to be read (0: never).

        Returns
        -------
        RunStop
            ``BUDGET`` or ``TX``.
        """
        m = self.machine
        end = m.cycle + int(round(dt_s * F_CPU))
        tx_stop = 0
        if until_rx > 0:
            tx_stop = m.tx_total + max(until_rx - m.uart_available(), 0)
            if tx_stop <= m.tx_total:
                return RunStop.TX
        while True:
            rem = end - m.cycle
            if rem <= 0:
                return RunStop.BUDGET
            st = m.run(min(rem, self._max_step), tx_stop)
            if m.cycle - self._plant_cycle >= self._max_step:
                self.sync()
            if st is RunStop.STALE_ADC:
                self.sync()
                self._refresh()
                m.resolve_pending()
            elif st is RunStop.TX:
                return st
            elif st is RunStop.HALTED:
                raise AvrSimError(
                    f"the simulated ATmega2560 stopped at t={m.t_s:.6f} s "
                    f"(firmware {m.elf} crashed or exited); expected it to run forever"
                )

    def sync(self) -> None:
        """Step the plant up to the simulated time now (with the exact on-fractions)."""
        m = self.machine
        now = m.cycle
        dc = now - self._plant_cycle
        if dc <= 0:
            return
        on = m.take_on_cycles()
        duties = [min(max(c / dc, 0.0), 1.0) for c in on]
        for k in range(self._n):
            self._on_time_s[k] += on[k] / F_CPU
        dt = dc / F_CPU
        n = max(1, math.ceil(dt / self._substep - 1e-9))
        for _ in range(n):
            self.plant.step(dt / n, duties)
        self._plant_cycle = now
        self.plant_steps += 1

    def _refresh(self) -> None:
        p = self.plant
        adc = p.adc
        taps = p.taps_volts
        table = []
        for k in range(self._n):
            per_state = []
            for on in (False, True):
                rows = []
                for _ in range(RING):
                    v1, v2, v3 = taps(k, on)
                    rows.append((adc(v1), adc(v2), adc(v3)))
                per_state.append(rows)
            table.append(per_state)
        self.machine.set_tables(table, adc(p.displacement_volts()), adc(p.load_volts()))

    # ------------------------------------------------------------------ UART
    def write(self, data: bytes) -> int:
        """Host bytes to the device (delivered at the baud rate as it reads them)."""
        return self.machine.uart_write(data)

    def read(self, n: int = 1 << 16) -> bytes:
        """Device bytes already sent, up to ``n``."""
        return self.machine.uart_read(n)

    def available(self) -> int:
        """Device bytes waiting to be read."""
        return self.machine.uart_available()
