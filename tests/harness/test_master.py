"""The master on mock FMUs: time grid, ordering and delays, errors, overrides, recording."""

from __future__ import annotations

import ctypes
import io
import math

import numpy as np
import pytest
from harness_systems import mock_system

from foilcosim.graph import AlgebraicLoopError
from foilcosim.master import (
    ConfigurationError,
    Master,
    MasterOptions,
    SimulationError,
    simulate,
    steps_between,
)
from foilcosim.observers import CsvRecorder, MemoryRecorder, ProgressBar, read_csv
from foilcosim.ssd import pack_ssp, read_ssp, write_ssp_folder

H = 0.125  # a power of two: every sum below is exact in binary floating point


def _run(system, sources, stop=None, start=None, **options):
    rec = MemoryRecorder()
    master = Master(system, sources, MasterOptions(**options))
    try:
        master.setup()
        master.initialize(start)
        master.run(stop, [rec])
        schedule = list(master.schedule)
    finally:
        master.terminate()
    return rec, schedule


def test_time_grid_is_t0_plus_k_h(mock_sources):
    system = mock_system([("counter", "MockCounter")], [], step_size=0.1)
    rec, _ = _run(system, mock_sources, stop=3.5, start=1.5, record=["counter.last_time",
                                                                     "counter.y"])
    n = steps_between(1.5, 3.5, 0.1)
    assert n == 20
    grid = 1.5 + np.arange(n + 1) * 0.1
    assert len(rec) == n + 1  # t0 after initialization, then after each macro step
    assert np.array_equal(rec.k, np.arange(n + 1))
    assert np.array_equal(rec.time, grid)  # bit-exact
    # the FMU saw doStep(t_k, h) with exactly t_k: sample k+1 holds the t_k of step k
    assert np.array_equal(rec["counter.last_time"][1:], grid[:-1])
    assert np.array_equal(rec["counter.y"], np.arange(n + 1))
    accumulated = [1.5]
    for _ in range(n):
        accumulated.append(accumulated[-1] + 0.1)
    assert not np.array_equal(np.array(accumulated), grid)  # t += h would have drifted


def test_stop_time_must_be_a_multiple_of_the_step(mock_sources):
    assert steps_between(0.0, 0.3, 0.1) == 3  # 0.3/0.1 = 2.9999999999999996
    assert steps_between(0.0, 100.0, 0.005) == 20000
    with pytest.raises(ConfigurationError, match=r"not an integer multiple of the step 0.1"):
        steps_between(0.0, 1.05, 0.1)
    with pytest.raises(ConfigurationError, match=">= the start time"):
        steps_between(1.0, 0.5, 0.1)
    system = mock_system([("counter", "MockCounter")], [], step_size=0.1)
    master = Master(system, mock_sources)
    with master:
        master.initialize()
        with pytest.raises(ConfigurationError, match="not an integer multiple"):
            master.run(1.05)
    assert not master.workdir.exists()


@pytest.mark.parametrize(
    ("ordering", "order", "delay"),
    [("gauss-seidel", None, 0), ("jacobi", None, 1), ("gauss-seidel", ["integ", "counter"], 1)],
)
def test_counter_to_integrator_delays(mock_sources, ordering, order, delay):
    system = mock_system([("counter", "MockCounter"), ("integ", "MockIntegrator")],
                         ["counter.y -> integ.u"])
    rec, _ = _run(system, mock_sources, ordering=ordering, order=order, record=["integ.x"])
    n = np.arange(9)  # 1.0 s / 0.125 s = 8 steps
    # x_n = h sum_{j<n} u_j with u_j = y_{j+1} (Gauss-Seidel: counter stepped first) or y_j
    # (Jacobi, or integrator stepped first: one-step delay)
    expected = H * n * (n + 1) / 2 if delay == 0 else H * n * (n - 1) / 2
    assert np.array_equal(rec["integ.x"], expected)


@pytest.mark.parametrize(
    ("ordering", "order"),
    [("gauss-seidel", None), ("jacobi", None), ("gauss-seidel", ["counter", "integ", "gain"])],
)
def test_feedthrough_chain_resolves_without_delay(mock_sources, ordering, order):
    system = mock_system(
        [("counter", "MockCounter"), ("gain", "MockGain"), ("integ", "MockIntegrator")],
        ["counter.y -> gain.u", "gain.y -> integ.u"],
    )
    rec, schedule = _run(system, mock_sources, ordering=ordering, order=order,
                         record=["integ.x"])
    n = np.arange(9)
    assert np.array_equal(rec["gain.y"], 2 * rec["counter.y"])  # consistent at every sample
    gs = ordering == "gauss-seidel"
    expected = H * n * (n + 1) if gs else H * n * (n - 1)  # the gain adds no delay of its own
    assert np.array_equal(rec["integ.x"], expected)
    if order is not None:  # the gain is stepped last but refreshed before the integrator reads it
        assert schedule == ["step counter", "refresh gain", "step integ", "step gain"]
    elif gs:
        assert schedule == ["step counter", "step gain", "step integ"]


def test_integer_and_boolean_connections(mock_sources):
    system = mock_system([("counter", "MockCounter"), ("integ", "MockIntegrator")],
                         ["counter.n -> integ.m", "counter.flag -> integ.b"])
    rec, _ = _run(system, mock_sources, record=["integ.m_seen", "integ.b_seen"])
    assert rec.names[:2] == ["counter.n", "counter.flag"]
    assert np.array_equal(rec["integ.m_seen"], np.arange(9))  # latched n_{k+1} (Gauss-Seidel)
    assert np.array_equal(rec["integ.b_seen"], [0.0] + [1.0] * 8)


def test_fmu_failure_is_reported_and_the_csv_kept(mock_sources, tmp_path):
    # failer declared (and instantiated) first: its messages must not land on the counter
    system = mock_system([("failer", "MockFailer"), ("counter", "MockCounter")],
                         ["counter.y -> failer.u"], step_size=0.1, stop_time=2.0)
    csv_path = tmp_path / "run.csv"
    csv = CsvRecorder(csv_path, flush_every=1000)  # nothing flushed before the end
    mem = MemoryRecorder()
    options = MasterOptions(overrides={"failer.fail_time": 0.5}, record=["failer.y"])
    master = Master(system, mock_sources, options)
    master.setup()
    master.initialize()
    with pytest.raises(SimulationError) as info:
        master.run(observers=[csv, mem])
    err = info.value
    assert err.component == "failer"
    assert err.time == 5 * 0.1  # t_5, bit-exact
    assert err.function == "fmi2DoStep" and err.status == "discard"
    assert err.messages == ["MockFailer: deliberate failure at t=0.5"]
    assert "component 'failer': fmi2DoStep failed at t = 0.5 s" in str(err)
    assert "deliberate failure at t=0.5" in str(err)
    assert master.logs("failer") == [(3, "logStatusError", err.messages[0])]
    assert master.logs("counter") == []
    assert csv.status == "error" and mem.status == "error"
    data = read_csv(csv_path)
    assert data.dtype.names == ("time", "failer.y", "counter.y")
    assert np.array_equal(data["time"], np.arange(6) * 0.1)  # t0 .. t5, the last good sample
    assert np.array_equal(data["counter.y"], np.arange(6))
    assert np.array_equal(data["failer.y"], mem["failer.y"])
    assert master.workdir is not None and not master.workdir.exists()  # FMUs freed, files gone
    master.terminate()  # idempotent


def test_failure_during_initialization_is_reported(mock_sources):
    system = mock_system([("counter", "MockCounter"), ("failer", "MockFailer")],
                         ["counter.y -> failer.u"])
    master = Master(system, mock_sources, MasterOptions(overrides={"failer.fail_in_init": True}))
    master.setup()
    with pytest.raises(SimulationError) as info:
        master.initialize()
    err = info.value
    assert (err.component, err.time, err.function) == ("failer", 0.0, "fmi2ExitInitializationMode")
    assert err.status == "fatal"  # pythonfmu: an exception escaping the slave is fatal
    assert any("deliberate failure in initialization" in m for m in err.messages)
    assert not master.workdir.exists()


def test_csv_round_trips_the_floats_exactly(mock_sources, tmp_path):
    system = mock_system([("counter", "MockCounter"), ("integ", "MockIntegrator")],
                         ["counter.y -> integ.u"], step_size=0.1)
    csv = CsvRecorder(tmp_path / "r.csv", flush_every=3)
    mem = MemoryRecorder()
    master = Master(system, mock_sources, MasterOptions(record=["integ.x"]))
    with master:
        master.initialize()
        master.run(1.0, [csv, mem])
    data = read_csv(tmp_path / "r.csv")
    assert csv.status == "ok"
    for name in ("time", "counter.y", "integ.x"):
        assert np.array_equal(data[name], mem[name])
    assert data["integ.x"][-1] != 0.1 * 55  # not a short decimal: exactness is tested
    assert np.array_equal(mem.result()["integ.x"], mem["integ.x"])


def test_two_gains_in_a_loop_are_reported_at_setup(mock_sources):
    system = mock_system([("g1", "MockGain"), ("g2", "MockGain")],
                         ["g1.y -> g2.u", "g2.y -> g1.u"])
    master = Master(system, mock_sources)
    with pytest.raises(AlgebraicLoopError, match=r"g1, g2: g1.u -> g1.y -> g2.u -> g2.y"):
        master.setup()
    assert not master.workdir.exists()


@pytest.mark.parametrize(
    ("name", "close"),
    [("counter.ofset", "counter.offset"), ("countr.offset", "counter"),
     ("counter.incremnt", "counter.increment")],
)
def test_unknown_override_names_are_reported_with_close_names(mock_sources, name, close):
    system = mock_system([("counter", "MockCounter")], [])
    master = Master(system, mock_sources, MasterOptions(overrides={name: 1}))
    with pytest.raises(ConfigurationError, match=rf"{name}.*close names: .*{close}"):
        master.setup()


@pytest.mark.parametrize(
    ("name", "value", "message"),
    [
        ("counter.offset", "abc", "is not a number"),
        ("counter.offset", True, "is not a number"),
        ("counter.offset", math.nan, "is not finite"),
        ("counter.increment", 2.5, "is not an integer"),
        ("counter.increment", True, "is not an integer"),
        ("counter.increment", 2**31, "outside the 32-bit range"),
        ("counter.enabled", 1, "is not a bool"),
        ("counter.label", 3, "is not a str"),
        ("counter.y", 1.0, "causality output"),
        ("integ.u", 1.0, "driven by the connection counter.y -> integ.u"),
    ],
)
def test_override_type_mismatch(mock_sources, name, value, message):
    system = mock_system([("counter", "MockCounter"), ("integ", "MockIntegrator")],
                         ["counter.y -> integ.u"])
    master = Master(system, mock_sources, MasterOptions(overrides={name: value}))
    with pytest.raises(ConfigurationError, match=rf"{name}.*{message}"):
        master.setup()


def test_ssv_values_then_overrides_from_a_packed_archive(mock_fmus, mock_sources, tmp_path):
    system = mock_system(
        [("counter", "MockCounter"), ("integ", "MockIntegrator")], ["counter.y -> integ.u"],
        parameter_sets={
            "counter": {"increment": ("Integer", 3), "offset": ("Real", 1.0),
                        "label": ("String", "from ssv")},
            "integ": {"x0": ("Real", 0.5)},
        },
    )
    write_ssp_folder(system, tmp_path / "src")
    archive = pack_ssp(tmp_path / "src", mock_sources, tmp_path / "mock.ssp")
    loaded = read_ssp(archive)
    overrides = {"counter.offset": "10", "counter.enabled": "true", "counter.label": "cli"}
    rec = MemoryRecorder()
    master = Master(loaded, options=MasterOptions(overrides=overrides, record=["integ.x"]))
    with master:  # FMUs found through loaded.origin, the archive
        master.initialize()
        assert master.get("counter.label") == "cli"
        assert master.get("counter.increment") == 3
        master.run(observers=[rec])
    k = np.arange(9)
    assert np.array_equal(rec["counter.y"], 10.0 + 3 * k)  # offset: override; increment: ssv
    assert rec["integ.x"][0] == 0.5  # x0 from the ssv


def test_unknown_record_name_and_bad_order(mock_sources):
    system = mock_system([("counter", "MockCounter"), ("integ", "MockIntegrator")],
                         ["counter.y -> integ.u"])
    with pytest.raises(ConfigurationError, match=r"record 'integ.xx'.*close names: integ.x"):
        Master(system, mock_sources, MasterOptions(record=["integ.xx"])).setup()
    with pytest.raises(ConfigurationError, match=r"record 'counter.label'.*String"):
        Master(system, mock_sources, MasterOptions(record=["counter.label"])).setup()
    with pytest.raises(ConfigurationError, match=r"order.*missing \['integ'\]"):
        Master(system, mock_sources, MasterOptions(order=["counter"])).setup()
    with pytest.raises(ConfigurationError, match="ordering"):
        MasterOptions(ordering="newton")
    with pytest.raises(ConfigurationError, match="not found"):
        Master(system, {**mock_sources, "resources/MockCounter.fmu": "/nonexistent.fmu"}).setup()


def test_progress_bar_and_simulate(mock_sources):
    system = mock_system([("counter", "MockCounter")], [])
    shown, hidden = io.StringIO(), io.StringIO()  # StringIO is not a terminal
    result = simulate(system, mock_sources, MasterOptions(record=["counter.y"]),
                      observers=[ProgressBar(shown, force=True), ProgressBar(hidden)])
    assert np.array_equal(result["counter.y"], np.arange(9))
    assert np.array_equal(result["time"], np.arange(9) * H)
    assert "100.0%" in shown.getvalue() and "[ok]" in shown.getvalue()
    assert hidden.getvalue() == ""


# the orderings as strategy objects, on recording stand-ins (no FMU) ------------------------


_SET = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t,
                        ctypes.c_void_p)
_STEP = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double,
                         ctypes.c_int)


class _CallLog:
    """A stand-in for one bound slave: its fmi2SetReal / fmi2DoStep / fmi2GetReal are C
    callbacks that append (name, operation[, t, h]) to log, called by the master's C round.

    One Real input (reading signal 0) and one Real output (signal `out`) each, so that every
    set, step and get is one FMI call.
    """

    def __init__(self, name, log, signals, out, step_status=0):
        from foilcosim.master.slave import vr_array

        self.name, self.log, self.failed_status = name, log, -1
        self.signals, self.embeds_python, self.component_address = signals, False, None
        self.n_in_real, self.n_out_real = 1, 1
        self.n_in_int = self.n_out_int = self.n_in_bool = self.n_out_bool = 0
        self.in_real_vr, self.out_real_vr = vr_array([0]), vr_array([1])
        self.in_real_src, self.in_real_buf = np.array([0], dtype=np.intp), np.zeros(1)
        self.in_real_scale, self.out_start = None, out
        self._step_status = step_status
        self._callbacks = (_SET(lambda c, vr, n, v: self._call("set")),
                           _STEP(self._step),
                           _SET(lambda c, vr, n, v: self._call("read")))
        self.functions = dict(zip(("fmi2SetReal", "fmi2DoStep", "fmi2GetReal"),
                                  (ctypes.cast(f, ctypes.c_void_p).value
                                   for f in self._callbacks), strict=True))

    def _call(self, what):
        self.log.append((self.name, what))
        return 0

    def _step(self, c, t, h, flag):  # the fmi2DoStep signature, returns the status
        self.log.append((self.name, "step", t, h))
        return self._step_status

    def messages(self):
        return ["mock message"]


def _strategy(name, step_status=0):
    from foilcosim.master import STRATEGIES
    from foilcosim.master.schedule import Schedule

    log, signals = [], np.zeros(3)
    a, b, f = (_CallLog(n, log, signals, i, step_status if n == "b" else 0)
               for i, n in enumerate("abf"))
    # Gauss-Seidel: step a, refresh the feedthrough f, step b; f is the feedthrough component
    plan = Schedule(gs_ops=[(1, a), (0, f), (1, b)], refresh_all=[f])
    return STRATEGIES[name]([a, b, f], plan), log


def test_every_ordering_is_a_strategy_behind_one_interface():
    from foilcosim.master import ORDERINGS, STRATEGIES, Ordering

    assert ORDERINGS == ("gauss-seidel", "jacobi", "jacobi-plain")
    assert ORDERINGS == tuple(STRATEGIES)
    for name, cls in STRATEGIES.items():
        assert issubclass(cls, Ordering) and cls.name == name
    with pytest.raises(ConfigurationError, match=r"'seidel' not in \('gauss-seidel', 'jacobi'"):
        MasterOptions(ordering="seidel")


@pytest.mark.parametrize(
    ("name", "calls", "schedule"),
    [
        ("gauss-seidel",
         ["a set", "a step", "a read", "f set", "f read", "b set", "b step", "b read"],
         ["step a", "refresh f", "step b"]),
        ("jacobi",
         ["a set", "b set", "f set", "a step", "b step", "f step", "a read", "b read", "f read",
          "f set", "f read"],
         ["set inputs a", "set inputs b", "set inputs f", "step a", "step b", "step f",
          "read outputs a", "read outputs b", "read outputs f", "refresh f"]),
        ("jacobi-plain",
         ["a set", "b set", "f set", "a step", "b step", "f step", "a read", "b read", "f read"],
         ["set inputs a", "set inputs b", "set inputs f", "step a", "step b", "step f",
          "read outputs a", "read outputs b", "read outputs f"]),
    ],
)
def test_ordering_round_makes_the_calls_its_schedule_states(name, calls, schedule):
    strategy, log = _strategy(name)
    assert strategy.schedule == schedule
    assert [s.name for s in strategy.refresh_init] == ["f"]  # initialization resolves it always
    strategy.round(0.25, H)
    assert [f"{e[0]} {e[1]}" for e in log] == calls
    assert {e[2:] for e in log if e[1] == "step"} == {(0.25, H)}  # doStep(t_k, h) exactly
    log.clear()
    strategy.round(0.375, H)  # the same calls again (the program is compiled once)
    assert [f"{e[0]} {e[1]}" for e in log] == calls


@pytest.mark.parametrize("name", ["gauss-seidel", "jacobi", "jacobi-plain"])
def test_ordering_round_names_the_failing_component(name):
    strategy, _ = _strategy(name, step_status=3)  # fmi2Error from b's doStep
    with pytest.raises(SimulationError) as info:
        strategy.round(0.5, H)
    err = info.value
    assert (err.component, err.function, err.status, err.time) == ("b", "fmi2DoStep", "error",
                                                                    0.5)
    assert err.messages == ["mock message"]
    assert strategy.slaves[1].failed_status == 3  # terminate() will only free it


def test_without_the_round_library_setup_says_why(mock_sources, monkeypatch):
    """The master has one round, in C: no compiler is a ConfigurationError at setup, naming it
    (and the FMUs already instantiated are released)."""
    from foilcosim import nativebuild
    from foilcosim.master import fmiround

    monkeypatch.setattr(nativebuild, "build_round_library", lambda: (None, "no C compiler"))
    fmiround._functions.cache_clear()
    try:
        system = mock_system([("counter", "MockCounter")], [])
        master = Master(system, mock_sources, MasterOptions(record=["counter.y"]))
        with pytest.raises(ConfigurationError, match=r"round.*no C compiler.*C compiler"):
            master.setup()
        assert all(sl.fmu is None for sl in master._slaves)
    finally:
        fmiround._functions.cache_clear()
