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


def state_round_trip(slave, feed, outputs, split: int, end: int, h: float = 0.005):
    """The FMU state through JSON: step ``slave`` over ticks 0..split-1 (``feed(slave, k)`` sets
    the inputs of tick k), save its state, step on to ``end`` recording ``outputs(slave)``;
    restore the state into a fresh instance of the same class and step it over the same ticks.

    Returns (the outputs after the save, those of the restored copy, the restored copy).
    """
    import json

    for k in range(split):
        feed(slave, k)
        assert slave.do_step(k * h, h), [m.msg for m in slave.log_queue]
    state = json.loads(json.dumps(slave._get_fmu_state()))
    ref = []
    for k in range(split, end):
        feed(slave, k)
        slave.do_step(k * h, h)
        ref.append(outputs(slave))
    fresh = type(slave)(instance_name="restored")
    fresh._set_fmu_state(state)
    again = []
    for k in range(split, end):
        feed(fresh, k)
        assert fresh.do_step(k * h, h), [m.msg for m in fresh.log_queue]
        again.append(outputs(fresh))
    return ref, again, fresh
