"""foilcosim: SSP reading, the fmpy-based master algorithm and the paper's studies."""

__version__ = "0.1.0"
