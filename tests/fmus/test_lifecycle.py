"""Many instantiations of every FMU in one host process: no reference leak that kills the host.

pythonfmu 0.7.0's binary drops a reference to the script module's globals per instantiation;
fmu_base compensates (see ``_hold_module_globals``). Without it, a controller FMU instantiated and
freed once makes the next garbage collection segfault the host.
"""

import gc
import sys

import pytest
from fmu_driver import Instance

from foilcosim.fmubuild import fmu_scripts, model_identifier
from foilcosim.fmubundle import bundle_package

pytestmark = pytest.mark.fmu
SCRIPTS = {model_identifier(s): s.stem for s in fmu_scripts()}


@pytest.mark.parametrize("name", sorted(SCRIPTS))
def test_repeated_instantiation_keeps_the_script_module_alive(fmu_dir, name):
    counts = []
    qualified = f"{bundle_package(fmu_dir / f'{name}.fmu')}.{SCRIPTS[name]}"  # slavemodule.txt
    for _ in range(6):
        inst = Instance(fmu_dir / f"{name}.fmu")
        inst.step(0.005)
        inst.close()
        gc.collect()  # would crash here on a freed module dict
        module = sys.modules[qualified]
        counts.append(sys.getrefcount(module.__dict__))
        assert isinstance(module.__dict__, dict) and module.__dict__["__name__"] == qualified
    assert counts == sorted(counts)  # never decreasing
