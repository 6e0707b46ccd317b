"""Streaming runs keep no record; archives and XML are size- and
entity-safe; lxml pinned to a version whose parsers do not read external entities.
"""

from __future__ import annotations

import io
import math
import zipfile

import lxml
import pytest
from lxml import etree

from foilcosim.master import ConfigurationError, check_fmu_archive, simulate
from foilcosim.observers import MemoryRecorder, RunningMetrics
from foilcosim.ssd import MAX_XML_MEMBER, SspError, read_ssp, validate_ssd
from foilcosim.studies import Case, case_metrics, case_system
from foilcosim.studies.case_metrics import case_settings, case_signals


def _run(case, fmu_dir, memory):
    from pathlib import PurePosixPath

    system, options = case_system(case, fmu_dir)
    running = RunningMetrics(case_settings(case), case_signals(case))
    data = simulate(system, lambda s: fmu_dir / PurePosixPath(s).name, options,
                    start_time=case.start, stop_time=case.stop, observers=[running],
                    memory=memory)
    return data, running.result()


@pytest.mark.fmu
@pytest.mark.parametrize("step_time", [None, 2.0])
def test_running_metrics_equal_the_metrics_of_the_whole_record(fmu_dir, step_time):
    case = Case(controller="afontsmc", angle_deg=60.0, hs=1.5, seed=3, stop=4.0, step=0.005,
                window_start=1.0, step_time=step_time)
    data, running = _run(case, fmu_dir, memory=True)
    whole = case_metrics(case, data)
    assert set(running) == set(whole)
    for name, value in whole.items():  # one accumulator, the same blocks: the same bits
        assert repr(running[name]) == repr(value), name


@pytest.mark.fmu
def test_streaming_run_keeps_no_record(fmu_dir, monkeypatch):
    created = []
    original = MemoryRecorder.__init__

    def spy(self, *a, **k):
        created.append(self)
        original(self, *a, **k)

    monkeypatch.setattr(MemoryRecorder, "__init__", spy)
    case = Case(controller="tsmc", angle_deg=60.0, hs=1.5, seed=0, stop=0.5, step=0.005,
                window_start=0.0)
    data, running = _run(case, fmu_dir, memory=False)
    assert data == {} and created == [] and math.isfinite(running["heave_rmse"])


def _bomb(tmp_path, member: str, size: int):
    path = tmp_path / "bomb.ssp"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        with zf.open(member, "w", force_zip64=True) as f:
            chunk = b" " * 2**20
            for _ in range(size // 2**20):
                f.write(chunk)
    return path


def test_ssd_zip_bomb_refused_before_parsing(tmp_path):
    """Was: a 1.9 MB .ssp holding a 500 MB SSD reached 1.06 GB RSS before libxml2 refused."""
    path = _bomb(tmp_path, "SystemStructure.ssd", 64 * 2**20)  # 64 MiB of blanks, ~64 KiB zip
    assert path.stat().st_size < 2**20
    with pytest.raises(SspError, match=f"more than the limit of {MAX_XML_MEMBER:,}"):
        read_ssp(path)


def test_fmu_unpacking_to_more_than_the_limit_is_refused(tmp_path):
    from foilcosim.master import fmufiles as master  # where check_fmu_archive reads the limit

    path = tmp_path / "big.fmu"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("modelDescription.xml", "<x/>")
        zf.writestr("resources/a.bin", b"\0" * 2**20)
    check_fmu_archive(path)  # under the limit
    old = master.MAX_FMU_BYTES
    try:
        master.MAX_FMU_BYTES = 2**19
        with pytest.raises(ConfigurationError, match="refused unextracted"):
            check_fmu_archive(path)
    finally:
        master.MAX_FMU_BYTES = old


SECRET = "XXE-SECRET-4f1d"


def _xxe_payload(tmp_path) -> bytes:
    secret = tmp_path / "secret.txt"
    secret.write_text(SECRET)
    return (f'<?xml version="1.0"?><!DOCTYPE r [<!ENTITY x SYSTEM "file://{secret}">]>'
            '<r>&x;</r>').encode()


def test_no_lxml_parser_reads_external_entities(tmp_path):
    """lxml < 5.0 resolved external entities in XMLParser; < 6.1 still in iterparse
    (CVE-2026-41066; measured: 4.9.4 both, 5.0.0-6.0.2 iterparse only, 6.1.0 neither)."""
    payload = _xxe_payload(tmp_path)
    texts = []
    try:
        root = etree.parse(io.BytesIO(payload), etree.XMLParser()).getroot()
        texts.append(etree.tostring(root).decode())
    except etree.XMLSyntaxError:
        pass
    try:
        texts += [el.text or "" for _, el in etree.iterparse(io.BytesIO(payload))]
    except etree.XMLSyntaxError:
        pass
    assert not any(SECRET in t for t in texts), lxml.__version__


def test_ssd_with_an_external_entity_is_refused_without_reading_it(tmp_path):
    with pytest.raises(SspError) as info:
        validate_ssd(_xxe_payload(tmp_path), file="xxe.ssd")
    assert SECRET not in str(info.value)


def test_lxml_pin_is_at_the_boundary():
    from importlib.metadata import requires

    pins = [r for r in requires("foilcosim") if r.startswith("lxml")]
    assert pins == ["lxml>=6.1.0"]
    assert tuple(int(x) for x in lxml.__version__.split(".")[:2]) >= (6, 1)
