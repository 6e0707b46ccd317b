"""One FMU instance of a run: its model description, fmpy object, logs and exchange buffers.

The per-step FMI calls are made by the master's round in C (:mod:`foilcosim.master.fmiround`)
from the buffers :mod:`foilcosim.master.exchange` fills and the addresses :meth:`Slave.bind`
resolves: the FMU's own exported fmi2Set*/fmi2Get*/fmi2DoStep, not fmpy's Python wrappers.

Lifetime: instantiate (one callbacks struct and logger per instance), the per-step operations,
then :meth:`release` (terminate and free, or leave a fatally failed instance allocated).
"""

from __future__ import annotations

import collections
import ctypes
import logging
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..ssd import Component
from .errors import STATUS, SimulationError

__all__ = ["Slave", "vr_array", "LEAKED", "FMI_CALLS"]

_log = logging.getLogger("foilcosim.master")

_LOG_LEVEL = (logging.DEBUG, logging.WARNING, logging.WARNING, logging.ERROR, logging.CRITICAL,
              logging.INFO)
LEAKED: list = []  # FMU objects deliberately never freed (after fmi2Fatal), kept referenced
FMI_CALLS = ("fmi2SetReal", "fmi2SetInteger", "fmi2SetBoolean", "fmi2DoStep", "fmi2GetReal",
             "fmi2GetInteger", "fmi2GetBoolean")
"""The FMI functions the master's round calls, in the order of its op kinds
(:mod:`foilcosim.master.fmiround`)."""


def _value(handle) -> int | None:
    """The address held by a ctypes ``c_void_p`` (or an int)."""
    return handle.value if isinstance(handle, ctypes.c_void_p) else handle


def vr_array(vrs: Sequence[int]):
    """A ctypes ``c_uint`` array of the value references `vrs` (length >= 1)."""
    arr = (ctypes.c_uint * max(len(vrs), 1))()
    for i, vr in enumerate(vrs):
        arr[i] = vr
    return arr


class Slave:
    """One FMU instance: its model description, fmpy object, logs and exchange plan."""

    def __init__(self, comp: Component, md, fmu_path: Path, log_capacity: int):
        self.name = comp.name
        self.source = comp.source
        self.md = md
        self.fmu_path = fmu_path
        self.variables = {v.name: v for v in md.modelVariables}
        self.logs: collections.deque = collections.deque(maxlen=log_capacity)
        self.errors: collections.deque = collections.deque(maxlen=100)
        self.fmu = None
        self.callbacks = None
        self.instantiated = False
        self.initialized = False
        self.failed_status = -1
        self.feedthrough = False
        # exchange plan (filled by foilcosim.master.exchange.plan_exchange)
        self.n_in_real = self.n_in_int = self.n_in_bool = 0
        self.n_out_real = self.n_out_int = self.n_out_bool = 0

    # the per-step calls ------------------------------------------------------------------

    def bind(self, signals: np.ndarray) -> None:
        """Resolve what the master's round (:mod:`foilcosim.master.fmiround`) calls (after
        instantiate).

        ``functions``: FMI function name -> the address of the FMU's own exported symbol;
        ``component_address``: the fmi2Component; ``embeds_python``: True for an FMU with our
        native layer (components/native), whose every call takes the GIL anyway.
        """
        dll = self.fmu.dll
        self.signals = signals
        self.component_address = _value(self.fmu.component)
        try:
            self.functions = {name: ctypes.cast(getattr(dll, name), ctypes.c_void_p).value
                              for name in FMI_CALLS}
        except AttributeError as e:
            raise SimulationError(self.name, None, "load library", "exception", [],
                                  f"the FMU exports no FMI 2.0 function: {e}") from None
        try:
            self.embeds_python = bool(getattr(dll, "foilcosim_native_layer", None))
        except (AttributeError, OSError):
            self.embeds_python = False

    def get(self, v) -> Any:
        """The current value of ModelVariable `v` (Booleans as bool, Strings as str)."""
        fmu = self.fmu
        getter = {"Real": fmu.getReal, "Integer": fmu.getInteger, "Enumeration": fmu.getInteger,
                  "Boolean": fmu.getBoolean, "String": fmu.getString}[v.type]
        value = getter([v.valueReference])[0]
        if v.type == "Boolean":
            return bool(value)
        if v.type == "String":
            return value.decode("utf-8") if isinstance(value, bytes) else value
        return value

    # logging ---------------------------------------------------------------------------

    def make_logger(self):
        from fmpy.fmi2 import fmi2CallbackLoggerTYPE

        logs, errors = self.logs, self.errors
        pylog = logging.getLogger(f"foilcosim.fmu.{self.name}")

        def logger(env, instance, status, category, message):
            try:
                text = message.decode("utf-8", "replace") if message else ""
                cat = category.decode("utf-8", "replace") if category else ""
                s = int(status)
                logs.append((s, cat, text))
                if s >= 3:
                    errors.append(text)
                if s >= 1:
                    pylog.log(_LOG_LEVEL[s] if 0 <= s < 6 else logging.ERROR, "%s", text)
            except Exception:  # noqa: BLE001 - nothing may escape into the C caller
                pass

        return fmi2CallbackLoggerTYPE(logger)

    def messages(self) -> list[str]:
        if self.errors:
            return list(self.errors)
        return [f"[{STATUS[s] if 0 <= s < 6 else s}] {t}" for s, _, t in list(self.logs)[-5:]]

    # lifetime ----------------------------------------------------------------------------

    def instantiate(self, unzipdir: str) -> None:
        """Load the FMU's library from `unzipdir` and fmi2Instantiate it (logging on)."""
        from fmpy import calloc, free
        from fmpy.fmi2 import (
            FMU2Slave,
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
        )

        try:
            self.fmu = FMU2Slave(
                guid=self.md.guid,
                unzipDirectory=unzipdir,
                modelIdentifier=self.md.coSimulation.modelIdentifier,
                instanceName=self.name,
            )
        except Exception as e:
            raise SimulationError(self.name, None, "load library", "exception", [],
                                  str(e)) from None
        # One callbacks struct and logger per instance. fmpy's addLoggerProxy is NOT used: it
        # keeps a single process-wide logger, so messages of every FMU would go to the last
        # registered logger (wrong component; a dangling pointer once that one is freed). The
        # cost: printf-style arguments of C FMUs are not substituted; pythonfmu passes the
        # finished text as the format string, which arrives verbatim (even with '%' in it).
        cb = fmi2CallbackFunctions()
        cb.logger = self.make_logger()
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.callbacks = cb
        try:
            self.fmu.instantiate(visible=False, callbacks=cb, loggingOn=True)
        except Exception as e:
            raise SimulationError(
                self.name, None, "fmi2Instantiate", "error", self.messages(), str(e)
            ) from None
        self.instantiated = True

    def release(self) -> None:
        """Terminate and free the instance, or unload its library (never raises).

        An instance that failed with status error is only freed (FMI 2.0 forbids fmi2Terminate
        then); one that failed with status fatal is neither terminated nor freed (freeing a
        pythonfmu FMU after a fatal exception crashes the process); failures are logged.
        """
        fmu = self.fmu
        if fmu is None:
            return
        if self.instantiated and self.failed_status >= 4:
            # After fmi2Fatal the instance is left allocated and its library loaded:
            # pythonfmu 0.7.0 has already released the Python slave when it reported the
            # fatal exception and releases it again in fmi2FreeInstance (measured: the
            # process segfaults at the next garbage collection). A leak of one dead
            # instance is the lesser evil.
            _log.debug("component %r: not freed after fmi2Fatal", self.name)
            LEAKED.append(fmu)
        elif self.instantiated:
            if self.initialized and self.failed_status < 3:
                try:
                    fmu.terminate()
                except Exception as e:  # noqa: BLE001
                    _log.warning("component %r: fmi2Terminate failed: %s", self.name, e)
            try:
                fmu.freeInstance()
            except Exception as e:  # noqa: BLE001
                _log.warning("component %r: fmi2FreeInstance failed: %s", self.name, e)
        else:
            try:
                fmu.freeLibrary()
            except Exception as e:  # noqa: BLE001
                _log.warning("component %r: unloading the library failed: %s", self.name, e)
        self.fmu = None
