"""``make dist`` (foilcosim.dist): folder, archive, SHA256SUMS, generated README, determinism,
errors. The FMUs are the project's (fmu_dir); the SSP archives are packed from them into a
temporary folder (foilcosim.system.pack_all, as ``make ssp`` does)."""

from __future__ import annotations

import gzip
import hashlib
import shutil
import subprocess
import sys
import tarfile
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description

from foilcosim.dist import DistError, build_dist, main, project_version
from foilcosim.distreadme import elf_dynamic
from foilcosim.nativebuild import LAYER_NAME
from foilcosim.system import pack_all


@pytest.fixture(scope="module")
def ssp_dir(fmu_dir, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("ssp_build")
    pack_all(fmu_dir, out)
    return out


@pytest.fixture(scope="module")
def dist(fmu_dir, ssp_dir, tmp_path_factory) -> tuple[Path, Path]:
    dest = tmp_path_factory.mktemp("dist")
    return dest, build_dist(dest, fmu_dir, ssp_dir)


def _members(archive: Path) -> dict[str, bytes]:
    with tarfile.open(archive) as tar:
        return {m.name: tar.extractfile(m).read() for m in tar.getmembers() if m.isfile()}


def test_folder_and_archive_hold_every_fmu_and_ssp(fmu_dir, ssp_dir, dist):
    dest, archive = dist
    top = f"foilcosim-{project_version()}"
    assert archive == dest / f"{top}.tar.gz"
    members = _members(archive)
    for sub, sources in (("fmus", sorted(fmu_dir.glob("*.fmu"))),
                         ("ssp", sorted(ssp_dir.glob("*.ssp")))):
        assert sources
        assert sorted(p.name for p in (dest / sub).iterdir()) == [p.name for p in sources]
        for src in sources:
            assert (dest / sub / src.name).read_bytes() == src.read_bytes()
            assert members[f"{top}/{sub}/{src.name}"] == src.read_bytes()
    for name in ("README.md", "SHA256SUMS"):
        assert members[f"{top}/{name}"] == (dest / name).read_bytes()


def test_sha256sums_verify(dist):
    dest, _ = dist
    lines = (dest / "SHA256SUMS").read_text().splitlines()
    listed = [line.split("  ", 1)[1] for line in lines]
    files = sorted(str(p.relative_to(dest)) for p in dest.rglob("*")
                   if p.is_file() and p.name not in ("SHA256SUMS",) and p.suffix != ".gz")
    assert listed == files
    for line in lines:
        digest, rel = line.split("  ", 1)
        assert hashlib.sha256((dest / rel).read_bytes()).hexdigest() == digest
    if shutil.which("sha256sum"):
        proc = subprocess.run(["sha256sum", "-c", "SHA256SUMS"], cwd=dest, capture_output=True,
                              text=True)
        assert proc.returncode == 0, proc.stdout + proc.stderr


def test_readme_names_every_fmu_and_its_ports(fmu_dir, dist):
    """fmpy's reader of modelDescription.xml is the independent oracle of the ports."""
    readme = (dist[0] / "README.md").read_text()
    for fmu in sorted(fmu_dir.glob("*.fmu")):
        md = read_model_description(str(fmu))
        assert f"`{fmu.name}`" in readme and f"### {md.coSimulation.modelIdentifier}" in readme
        assert md.description in readme
        section = readme.split(f"### {md.coSimulation.modelIdentifier}\n", 1)[1].split("###")[0]
        for causality in ("input", "output"):
            names = [v.name for v in md.modelVariables if v.causality == causality]
            assert f"{causality}s ({len(names)}):" in section
            for name in names:
                assert f"`{name}`" in section
        n_par = sum(v.causality == "parameter" for v in md.modelVariables)
        assert f"parameters: {n_par} " in section
    assert "sha256sum -c SHA256SUMS" in readme and "fmpy simulate fmus/" in readme


def test_readme_states_what_the_binary_links(fmu_dir, dist):
    """The binary's DT_NEEDED entries (read here with readelf when present) are the README's;
    with our loader, no libpython and the layer beside it."""
    readme = (dist[0] / "README.md").read_text()
    fmu = sorted(fmu_dir.glob("*.fmu"))[0]
    ident = read_model_description(str(fmu)).coSimulation.modelIdentifier
    with zipfile.ZipFile(fmu) as z:
        binary = z.read(f"binaries/linux64/{ident}.so")
    needed, runpath = elf_dynamic(binary)
    if shutil.which("readelf"):
        lib = dist[0] / "probe.so"
        lib.write_bytes(binary)
        text = subprocess.run(["readelf", "-d", str(lib)], capture_output=True,
                              text=True).stdout
        lib.unlink()
        assert [n for n in needed if f"[{n}]" in text] == needed
        assert not runpath or f"[{runpath}]" in text
    if f"binaries/linux64/{LAYER_NAME}" in zipfile.ZipFile(fmu).namelist():
        assert not [n for n in needed if "python" in n], needed
        assert f"DT_NEEDED: {', '.join(needed)}" in readme and LAYER_NAME in readme


def test_same_inputs_give_the_same_archive_bytes(fmu_dir, ssp_dir, dist, tmp_path):
    _, first = dist
    again = build_dist(tmp_path / "again", fmu_dir, ssp_dir)
    assert again.read_bytes() == first.read_bytes()
    raw = first.read_bytes()
    assert raw[4:8] == b"\0\0\0\0" and raw[3] & 0x08 == 0  # gzip: mtime 0, no file name
    with tarfile.open(first) as tar:
        members = tar.getmembers()
    assert [m.name for m in members] == sorted(m.name for m in members)
    assert all(m.mtime == 0 and m.uid == 0 and m.gid == 0 and not m.uname for m in members)


def test_rebuild_removes_what_the_last_one_wrote(fmu_dir, ssp_dir, tmp_path):
    dest = tmp_path / "dist"
    (dest / "fmus").mkdir(parents=True)
    (dest / "fmus" / "Gone.fmu").write_bytes(b"old")
    (dest / "foilcosim-0.0.1.tar.gz").write_bytes(b"old")
    (dest / "keep.txt").write_text("not ours")
    build_dist(dest, fmu_dir, ssp_dir)
    assert not (dest / "fmus" / "Gone.fmu").exists()
    assert not (dest / "foilcosim-0.0.1.tar.gz").exists()
    assert (dest / "keep.txt").exists()


def test_missing_inputs_name_the_make_target(fmu_dir, ssp_dir, tmp_path, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(DistError, match=r"no FMUs .* run `make fmus`"):
        build_dist(tmp_path / "d1", empty, ssp_dir)
    with pytest.raises(DistError, match=r"no SSP archives .* run `make ssp`"):
        build_dist(tmp_path / "d2", fmu_dir, empty)
    assert main(["--dest", str(tmp_path / "d3"), "--fmus", str(empty)]) == 2
    assert "make fmus" in capsys.readouterr().err


def test_ssp_of_another_build_is_refused(fmu_dir, ssp_dir, tmp_path):
    """An SSP archive whose FMU differs from fmus/ would ship two builds."""
    fmus = tmp_path / "fmus"
    shutil.copytree(fmu_dir, fmus, ignore=shutil.ignore_patterns(".*"))
    victim = sorted(fmus.glob("*.fmu"))[0]
    with zipfile.ZipFile(victim, "a") as z:
        z.writestr("documentation/extra.txt", "another build")
    with pytest.raises(DistError, match=rf"{victim.name} of another build .* `make ssp`"):
        build_dist(tmp_path / "d", fmus, ssp_dir)


def test_module_runs_as_a_command(fmu_dir, ssp_dir, tmp_path):
    dest = tmp_path / "cli"
    proc = subprocess.run([sys.executable, "-m", "foilcosim.dist", "--dest", str(dest),
                           "--fmus", str(fmu_dir), "--ssp", str(ssp_dir)],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert "MB" in proc.stdout and list(dest.glob("foilcosim-*.tar.gz"))
    assert gzip.decompress((next(dest.glob("*.tar.gz"))).read_bytes())


def test_readme_names_every_ssp_and_its_components(ssp_dir, dist):
    readme = (dist[0] / "README.md").read_text()
    for ssp in sorted(ssp_dir.glob("*.ssp")):
        line = next(s for s in readme.splitlines() if s.startswith(f"- `{ssp.name}`"))
        with zipfile.ZipFile(ssp) as z:
            fmus = [n.rsplit("/", 1)[1] for n in z.namelist() if n.endswith(".fmu")]
        assert fmus and all(f"({fmu})" in line for fmu in fmus)


def test_readme_of_the_stock_binary_says_preload(fmu_dir, tmp_path):
    """With pythonfmu's stock linux64 binary the README states the C hosts' LD_PRELOAD."""
    from foilcosim.distreadme import fmu_facts, render_readme
    from foilcosim.nativebuild import install, stock_layer

    fmu = tmp_path / "HeightReference.fmu"
    shutil.copyfile(fmu_dir / fmu.name, fmu)
    install(fmu, "HeightReference", stock_layer("test"))
    facts = fmu_facts(fmu)
    assert facts.linux64_stock
    readme = render_readme([facts], [], "0")
    assert "pythonfmu 0.7.0's stock binary" in readme and "LD_PRELOAD" in readme
