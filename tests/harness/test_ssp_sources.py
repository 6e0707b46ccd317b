"""Committed SSP sources: what the generator writes, valid SSP 1.0, runnable from an archive."""

from pathlib import Path

import numpy as np
import pytest

from foilcosim.master import MasterOptions, simulate
from foilcosim.ssd import read_ssp, validate_ssd, validate_ssv
from foilcosim.system import CONTROLLERS, SSP_SOURCES, pack_all, write_sources

pytestmark = pytest.mark.fmu


def files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


def test_committed_sources_are_up_to_date(fmu_dir, tmp_path):
    write_sources(fmu_dir, tmp_path)
    assert files(tmp_path) == files(SSP_SOURCES), (
        "ssp/ClosedLoop is stale: run `make ssp` and commit ssp/ClosedLoop"
    )


def test_committed_sources_validate():
    validate_ssd(SSP_SOURCES / "SystemStructure.ssd")
    for ssv in (SSP_SOURCES / "resources").glob("*.ssv"):
        validate_ssv(ssv)


def test_every_archive_runs_through_the_master(fmu_dir, tmp_path):
    archives = pack_all(fmu_dir, tmp_path)
    assert len(archives) == len(CONTROLLERS)
    for archive in archives:
        system = read_ssp(archive)
        assert [c.name for c in system.components] == [
            "reference", "plant", "sensor", "estimator", "observer", "controller", "actuator"
        ]
        assert system.experiment.step_size == 0.005
        result = simulate(system, None, MasterOptions(), stop_time=0.5)
        assert np.all(np.isfinite(result["plant.z"]))
        assert result["time"][-1] == 0.5
