"""One in-process FMU slave, initialized: the construction every slave test shares."""

from __future__ import annotations


def initialized(cls, instance_name: str = "slave", **params):
    """``cls(instance_name=...)`` after setupExperiment(0), the parameters set and
    exitInitializationMode (the FMI 2.0 sequence of an importer)."""
    slave = cls(instance_name=instance_name)
    slave.setup_experiment(0.0)
    for name, value in params.items():
        setattr(slave, name, value)
    slave.exit_initialization_mode()
    return slave
