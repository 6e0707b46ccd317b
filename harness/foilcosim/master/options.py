"""The options of a run (:class:`MasterOptions`), checked when made."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from .errors import ConfigurationError
from .orderings import ORDERINGS

__all__ = ["MasterOptions", "ORDERINGS"]


@dataclass
class MasterOptions:
    """Options of a run.

    Parameters
    ----------
    step_size : float, optional
        Macro (communication) step [s]; default: the SSD's OSP ``baseStepSize``.
    ordering : {'gauss-seidel', 'jacobi', 'jacobi-plain'}
        Master algorithm (:mod:`foilcosim.master.orderings`).
    order : sequence of str, optional
        Explicit Gauss-Seidel step order (a permutation of the components).
    overrides : mapping
        ``'component.variable'`` -> value, applied after the ``.ssv`` values. Reals take numbers
        or numeric strings, Integers ints or integer strings, Booleans bools or
        'true'/'false'/'1'/'0', Strings str.
    record : sequence of str
        ``'component.variable'`` to record in addition to every connected output.
    workdir : str, optional
        Folder in which a temporary extraction folder is made (default:
        :func:`default_workdir_parent`, tmpfs where available, else the system's temp dir).
    log_capacity : int
        Messages kept per component (older ones are dropped; error messages are kept apart).
    """

    step_size: float | None = None
    ordering: str = "gauss-seidel"
    order: Sequence[str] | None = None
    overrides: Mapping[str, Any] = field(default_factory=dict)
    record: Sequence[str] = ()
    workdir: str | None = None
    log_capacity: int = 1000

    def __post_init__(self):
        if self.ordering not in ORDERINGS:
            raise ConfigurationError(
                f"MasterOptions.ordering: {self.ordering!r} not in {ORDERINGS}"
            )
        if not isinstance(self.log_capacity, int) or self.log_capacity < 1:
            raise ConfigurationError(
                f"MasterOptions.log_capacity: {self.log_capacity!r}; a positive int is required"
            )
        if isinstance(self.record, str):
            self.record = [self.record]
