"""foilsim: the pure numerical core of the FSHC co-simulation component set.

Nothing in this package imports pythonfmu or fmpy: the physics (plant, waves), the numerics
(fractional operators) and the control laws (observer, controllers, actuator, reference) live here
and are tested directly. The FMU scripts in ``components/`` are thin adapters over it.
"""

__version__ = "0.1.0"
