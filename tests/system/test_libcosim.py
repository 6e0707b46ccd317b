"""Our SSP archives in libcosim (Open Simulation Platform) equal our master, bit for bit.

libcosim's fixed-step algorithm is Jacobi without resolving direct feedthrough; our master's
'jacobi-plain' ordering implements the same semantics, so the two engines must agree exactly on
every recorded signal. Skipped where the libcosimpy wheel does not exist (it is in the dev extra
for x86_64, CPython >= 3.11).
"""

import numpy as np
import pytest

pytest.importorskip("libcosimpy")

from foilcosim.engines import run_libcosim  # noqa: E402
from foilcosim.master import MasterOptions, simulate  # noqa: E402
from foilcosim.ssd import read_ssp  # noqa: E402
from foilcosim.system import CONTROLLERS, pack_all  # noqa: E402

pytestmark = pytest.mark.fmu
SIGNALS = ("plant.z", "plant.theta", "observer.dhat_z", "controller.cmd_fore",
           "controller.cmd_aft", "actuator.flap_fore", "actuator.excess_aft")


@pytest.fixture(scope="module")
def archives(fmu_dir, tmp_path_factory):
    return pack_all(fmu_dir, tmp_path_factory.mktemp("ssp"))


@pytest.mark.parametrize("index", range(len(CONTROLLERS)))
def test_libcosim_equals_our_master_in_its_ordering(archives, index):
    archive, stop = archives[index], 2.0
    theirs = run_libcosim(archive, stop, SIGNALS)
    ours = simulate(read_ssp(archive), None, MasterOptions(ordering="jacobi-plain"),
                    stop_time=stop)
    assert theirs["final_time"] == stop
    for name in SIGNALS:  # t0: libcosim samples only after its first step
        np.testing.assert_array_equal(theirs[name][1:], ours[name][1:], err_msg=name)
