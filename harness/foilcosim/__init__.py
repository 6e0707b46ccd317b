"""foilcosim: SSP reading, the fmpy-based master algorithm and the paper's studies.

The Python API (:mod:`foilcosim.api`, imported on first use so that ``import foilcosim`` stays
cheap): :func:`run` (one closed-loop case: metrics and signals), :func:`simulate_ssp` (any SSP
archive, as fmpy's), :func:`campaign` (a sweep spec: the tidy table).
"""

__version__ = "0.1.0"

_API = ("RunResult", "campaign", "run", "simulate_ssp")
__all__ = ["__version__", *_API]


def __getattr__(name: str):
    if name in _API:
        from foilcosim import api

        return getattr(api, name)
    raise AttributeError(f"module 'foilcosim' has no attribute {name!r}")


def __dir__():
    return sorted([*globals(), *_API])
