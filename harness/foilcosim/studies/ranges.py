"""The scenario and case quantities, each declared once: unit, allowed range, meaning, default.

One table (:data:`QUANTITIES`) read by the :class:`~foilcosim.studies.cases.Case` record, the
campaign spec's axes (``foilcosim.campaigns.spec``) and the command line's options and help
(``foilcosim.cli``), so the three accept the same values and say the same thing about them.
Each consumer names itself in its errors (``Case.angle_deg``, ``campaign spec: axes.angle``,
``--angle``); :meth:`Quantity.check` adds the value, the allowed range and the unit.

The ranges are envelopes of what the models are built for (sea states up to Hs 15 m, any
encounter angle, a coefficient perturbation up to +-50 %), not of what the paper ran.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

from foilcosim.studies.parameters import HS, STEP

__all__ = ["QUANTITIES", "Quantity"]


@dataclass(frozen=True)
class Quantity:
    """One case quantity: ``lo <= value <= hi`` (``lo < value`` with ``lo_open``) in ``unit``."""

    name: str
    unit: str
    lo: float
    hi: float
    description: str
    default: float | None = None
    integer: bool = False
    lo_open: bool = False

    def range_text(self) -> str:
        left = "(" if self.lo_open else "["
        if self.integer:
            return f"{left}{int(self.lo)}, {int(self.hi)}]"
        return f"{left}{self.lo:g}, {self.hi:g}]"

    def check(self, where: str, value, error=ValueError):
        """``value`` as float (int for an integer quantity); ``error`` naming ``where``, the
        value and the allowed range otherwise (booleans and non-numbers are refused too)."""
        unit = "" if self.unit == "1" else f" {self.unit}"
        kind = "an integer" if self.integer else "a number"
        if isinstance(value, bool) or not isinstance(
                value, numbers.Integral if self.integer else numbers.Real):
            raise error(f"{where} = {value!r}: {kind} in {self.range_text()}{unit} is required")
        v = int(value) if self.integer else float(value)
        above = v > self.lo if self.lo_open else v >= self.lo
        if not (math.isfinite(v) and above and v <= self.hi):
            raise error(f"{where} = {value!r}: allowed range is {self.range_text()}{unit}")
        return v

    def help(self) -> str:
        """One line for ``--help``: meaning, unit, range (argparse fills in the default)."""
        unit = "" if self.unit == "1" else f" [{self.unit}]"
        return f"{self.description}{unit}, allowed {self.range_text()} (default %(default)s)"


QUANTITIES: dict[str, Quantity] = {q.name: q for q in (
    Quantity("angle", "deg", 0.0, 360.0,
             "encounter angle: 0 following, 90 beam, 180 head seas", 60.0),
    Quantity("hs", "m", 0.0, 15.0, "significant wave height, 0 = calm water", HS),
    Quantity("seed", "1", 0, 2**31 - 1,
             "plant seed (wave phases and frequencies, coefficient perturbation)", 0,
             integer=True),
    Quantity("perturbation", "1", 0.0, 0.5,
             "relative +- perturbation of every plant coefficient (plant.perturbation)", 0.1),
    Quantity("noise_scale", "1", 0.0, 100.0,
             "sensor noise std as a multiple of the 'physical' scenario's", 1.0),
    Quantity("delay", "s", 0.0, 10.0, "measurement delay of all four sensor channels", 0.0),
    Quantity("rate_limit", "deg/s", 0.0, 1e4, "flap rate limit, 0 = none "
             "(actuator.rate_limit)", 0.0),
    Quantity("servo_lag", "s", 0.0, 10.0, "first-order servo lag, 0 = ideal "
             "(actuator.time_constant)", 0.0),
    Quantity("step", "s", 1e-6, 1.0, "macro step", STEP),
    Quantity("time", "s", 0.0, 1e6, "a time of the run (start, window start, step time)"),
    Quantity("stop", "s", 0.0, 1e6, "stop time", lo_open=True),
)}
"""name -> :class:`Quantity` (campaign axis names; ``time`` covers every time of a case)."""
