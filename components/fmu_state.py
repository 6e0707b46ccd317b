"""FMU state capture of the component set (fmi2Get/Set/Serialize/DeSerializeFMUstate).

Holds the build id and :class:`SlaveState`, the mixin of :class:`fmu_base.FoilSlave` that saves
and restores a complete FMU state: the registered variables + the core's evolving state
(fractional memories, integrators; the ``core_state``/``restore_core_state`` hooks) + the
base's own bookkeeping (time index, failure), JSON-serialisable, bit-exact.

- A state names the build that saved it (:data:`BUILD_ID`, ``<modelIdentifier>_<h>`` of the
  bundle package the code runs in, foilcosim.fmubundle) and is restored only into that build.
- A state given to setFMUstate is validated whole (its build and model, every variable name and
  type, the bookkeeping) and applied as one transaction: on any failure the instance is rolled
  back to where it was, so nothing is partly applied.
- A rejected state or undecodable state bytes raise ValueError with the reason, the instance
  marked failed first (every later doStep refused until fmi2Reset or a valid state restored).

FMUs must be built with ``--handle-state --serialize-state`` (``make fmus``).
"""

from __future__ import annotations

import copy
import json
import math

BUNDLE_PREFIX = "foilcosim_"
"""A built FMU's code is the package ``foilcosim_<modelIdentifier>_<h>`` (foilcosim.fmubundle,
whose PACKAGE_PREFIX this is; <h>: the hash of the bundled sources)."""

SOURCE_BUILD = "source"
"""The build id of the sources run in-process (``components/`` on sys.path, ``import fmu_base``)."""


def build_id(package: str | None) -> str:
    """The build id of FMU code in ``package``: ``<modelIdentifier>_<h>`` for a built FMU's
    package ``foilcosim_<modelIdentifier>_<h>``, :data:`SOURCE_BUILD` outside a bundle."""
    if package and package.startswith(BUNDLE_PREFIX):
        return package[len(BUNDLE_PREFIX):]
    return SOURCE_BUILD


BUILD_ID = build_id(__package__)
"""This code's build: every FMU state carries it, and a state of another build is refused."""

STATE_FORMAT = 2
_STATE_KEYS = frozenset({"format", "build", "model", "vars", "run", "core"})
_RUN_KEYS = frozenset({"t0", "h_int", "n", "error", "built"})


def _check_build(state: dict, model: str) -> None:
    """Raise ValueError naming both builds and the model unless ``state`` is of this build.

    Another build's state may hold another version's variables and core memory, so it is
    refused whole rather than decoded."""
    if state.get("build") != BUILD_ID:
        raise ValueError(
            f"{model}: FMU state saved by build {state.get('build')!r} (model "
            f"{state.get('model')!r}), this FMU is build {BUILD_ID!r}: a state is restored only "
            f"into the build that saved it")


class SlaveState:
    """Mixin of :class:`fmu_base.FoilSlave`: its FMU state (pythonfmu's state hooks).

    Uses the slave's ``VARIABLES``, ``_by_name``, ``_params``, ``modelName``, its bookkeeping
    ``_run`` (``t0``, ``h_int``, ``n``, ``error``, ``built``), ``_core_built``, ``_next``,
    ``_fail`` and the hooks ``build``, ``core_state`` and ``restore_core_state``."""

    def _get_fmu_state(self) -> dict:
        values = {v.name: getattr(self, v.name) for v in self.VARIABLES}
        core = self.core_state() if self._run["built"] else None  # None: nothing built yet
        return copy.deepcopy({"format": STATE_FORMAT, "build": BUILD_ID, "model": self.modelName,
                              "vars": values, "run": self._run, "core": core})

    def _check_fmu_state(self, state) -> None:
        """Raise ValueError (with the reason) unless `state` is a whole state of this FMU."""
        what = "FMU state"
        if not isinstance(state, dict):
            raise ValueError(f"{what} is a {type(state).__name__}, not a foilcosim state")
        if state.get("format") != STATE_FORMAT:
            raise ValueError(f"{what} format {state.get('format')!r} unsupported "
                             f"(this FMU writes format {STATE_FORMAT})")
        if set(state) != _STATE_KEYS:
            raise ValueError(f"{what} has keys {sorted(state)}, expected {sorted(_STATE_KEYS)}")
        if state["model"] != self.modelName:
            raise ValueError(f"{what} belongs to FMU {state['model']!r}, not {self.modelName!r}")
        _check_build(state, self.modelName)
        values = state["vars"]
        if not isinstance(values, dict) or set(values) != set(self._by_name):
            extra = sorted(set(values) - set(self._by_name)) if isinstance(values, dict) else []
            missing = sorted(set(self._by_name) - set(values)) if isinstance(values, dict) else []
            raise ValueError(f"{what}: variables differ from this FMU's (unknown {extra}, "
                             f"missing {missing})")
        kinds = {"Real": (float, int), "Integer": (int,), "Boolean": (bool,)}
        for name, value in values.items():
            var = self._by_name[name]
            ok = isinstance(value, kinds[var.fmi_type]) and (
                var.fmi_type == "Boolean" or not isinstance(value, bool))
            if not ok:
                raise ValueError(f"{what}: {name} = {value!r} is not a {var.fmi_type}")
        run = state["run"]
        if not isinstance(run, dict) or set(run) != _RUN_KEYS:
            raise ValueError(f"{what}: bookkeeping {run!r} malformed (keys {sorted(_RUN_KEYS)})")
        n, h = run["n"], run["h_int"]
        if isinstance(n, bool) or not isinstance(n, int) or n < 0:
            raise ValueError(f"{what}: step index n = {n!r} is not an integer >= 0")
        if h is not None and not (isinstance(h, float) and math.isfinite(h) and h > 0.0):
            raise ValueError(f"{what}: internal step {h!r} is not a finite positive float")
        if not (isinstance(run["t0"], float) and math.isfinite(run["t0"])):
            raise ValueError(f"{what}: start time {run['t0']!r} is not a finite float")

    def _set_fmu_state(self, state: dict) -> None:
        """Validate `state` whole, then apply it as one transaction (rollback on failure)."""
        try:
            self._check_fmu_state(state)
        except ValueError as exc:
            self._fail(exc, "setFMUstate")
            raise
        state = copy.deepcopy(state)
        saved, built = self._get_fmu_state(), self._core_built
        try:
            self._apply_fmu_state(state)
        except Exception as exc:  # the core refused its part: roll back to `saved`, then fail
            self._core_built = built
            self._apply_fmu_state(saved)
            self._core_built = built
            error = ValueError(f"{self.modelName}: FMU state rejected by the model "
                               f"({type(exc).__name__}: {exc}); nothing applied")
            self._fail(error, "setFMUstate")
            raise error from exc

    def _apply_fmu_state(self, state: dict) -> None:
        changed = any(getattr(self, v.name) != state["vars"][v.name] for v in self._params)
        for name, value in state["vars"].items():
            setattr(self, name, value)
        self._run = state["run"]
        self._next = None
        if self._run["built"]:
            if not self._core_built or changed:  # a core built from other parameter values
                self.build()
                self._core_built = True
            self.restore_core_state(state["core"])

    @classmethod
    def _fmu_state_from_bytes(cls, state: bytes) -> dict:
        """Decode serialized state bytes (JSON); ValueError with the reason if they are not one
        or were saved by another build.

        Only the encoding and the build are checked here (the instance is not known); the
        content is validated whole by setFMUstate."""
        try:
            decoded = json.loads(bytes(state).decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ValueError(f"FMU state bytes ({len(state)} bytes) are not a serialized "
                             f"foilcosim state: {exc}") from None
        if not isinstance(decoded, dict) or decoded.get("format") != STATE_FORMAT:
            raise ValueError(f"FMU state bytes ({len(state)} bytes) decode to JSON that is not a "
                             f"foilcosim state of format {STATE_FORMAT}")
        _check_build(decoded, cls.__name__)
        return decoded
