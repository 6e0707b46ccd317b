"""``make dist``: the FMUs and SSP archives for tool users, in one folder and one archive.

``python -m foilcosim.dist --dest dist`` writes::

    dist/fmus/*.fmu          copies of fmus/*.fmu (make fmus)
    dist/ssp/*.ssp           copies of ssp/build/*.ssp (make ssp)
    dist/README.md           generated from the FMUs: each FMU's role (its modelDescription
                             description), its ports with units, the Python it needs and how
                             its native layer finds it (read from the binary), a one-line check
    dist/SHA256SUMS          sha256sum format over the files above (``sha256sum -c`` in dist/)
    dist/foilcosim-<version>.tar.gz   all of it under ``foilcosim-<version>/``

A tar.gz rather than a zip: the FMUs and SSP archives are zips already, and tar carries the
modes and the fixed metadata below explicitly. The archive is deterministic: entries sorted,
mtime 0, uid/gid 0 without names, modes 0644 / 0755, gzip header mtime 0 and no file name, so the
same inputs give the same bytes. Every SSP archive must hold byte-for-byte the FMUs of
``fmus/`` (else the folder would ship two builds): a mismatch is an error naming ``make ssp``.
"""

from __future__ import annotations

import argparse
import gzip
import hashlib
import io
import shutil
import sys
import tarfile
import zipfile
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

from foilcosim.distreadme import fmu_facts, render_readme, ssp_facts

ROOT = Path(__file__).resolve().parents[2]
FMU_DIR = ROOT / "fmus"
SSP_DIR = ROOT / "ssp" / "build"
MANAGED = ("fmus", "ssp", "README.md", "SHA256SUMS")


class DistError(RuntimeError):
    """An input of ``make dist`` is missing or inconsistent; the message names the make target."""


def project_version() -> str:
    try:
        return version("foilcosim")
    except PackageNotFoundError as exc:
        raise DistError("dist: the foilcosim package is not installed (run `make venv`)") from exc


def _inputs(fmu_dir: Path, ssp_dir: Path) -> tuple[list[Path], list[Path]]:
    fmus = sorted(Path(fmu_dir).glob("*.fmu"))
    if not fmus:
        raise DistError(f"dist: no FMUs (*.fmu) in {fmu_dir}: run `make fmus` first")
    ssps = sorted(Path(ssp_dir).glob("*.ssp"))
    if not ssps:
        raise DistError(f"dist: no SSP archives (*.ssp) in {ssp_dir}: run `make ssp` first")
    return fmus, ssps


def check_consistent(fmus: list[Path], ssps: list[Path]) -> None:
    """Every FMU inside an SSP archive (``resources/X.fmu``) equals ``fmus/X.fmu`` byte for byte."""
    ours = {f.name: f.read_bytes() for f in fmus}
    for ssp in ssps:
        with zipfile.ZipFile(ssp) as archive:
            for name in sorted(archive.namelist()):
                if not (name.startswith("resources/") and name.endswith(".fmu")):
                    continue
                fmu = name.rsplit("/", 1)[1]
                if fmu not in ours:
                    raise DistError(f"dist: {ssp.name} holds {fmu}, which is not in fmus/: "
                                    "run `make ssp`")
                if archive.read(name) != ours[fmu]:
                    raise DistError(f"dist: {ssp.name} holds a {fmu} of another build than "
                                    f"fmus/{fmu}: run `make ssp`")


def sha256sums(folder: Path, files: list[str]) -> str:
    """``sha256sum`` text format (hash, two spaces, path relative to ``folder``), sorted."""
    lines = []
    for rel in sorted(files):
        digest = hashlib.sha256((folder / rel).read_bytes()).hexdigest()
        lines.append(f"{digest}  {rel}\n")
    return "".join(lines)


def _tar_info(name: str, size: int | None) -> tarfile.TarInfo:
    info = tarfile.TarInfo(name)
    info.mtime = 0
    info.uid = info.gid = 0
    info.uname = info.gname = ""
    if size is None:
        info.type, info.mode = tarfile.DIRTYPE, 0o755
    else:
        info.size, info.mode = size, 0o644
    return info


def write_archive(folder: Path, files: list[str], archive: Path, top: str) -> Path:
    """Pack ``files`` (relative to ``folder``) under ``top/`` into a deterministic tar.gz."""
    dirs = {top} | {f"{top}/{p}" for rel in files for p in _parents(rel)}
    entries = sorted([(d, None) for d in dirs] + [(f"{top}/{rel}", rel) for rel in files])
    raw = io.BytesIO()
    with tarfile.open(fileobj=raw, mode="w", format=tarfile.PAX_FORMAT) as tar:
        for name, rel in entries:
            if rel is None:
                tar.addfile(_tar_info(name, None))
            else:
                data = (folder / rel).read_bytes()
                tar.addfile(_tar_info(name, len(data)), io.BytesIO(data))
    partial = archive.with_name(archive.name + ".partial")
    with open(partial, "wb") as out:
        with gzip.GzipFile(filename="", mode="wb", fileobj=out, compresslevel=9, mtime=0) as gz:
            gz.write(raw.getvalue())
    partial.replace(archive)
    return archive


def _parents(rel: str) -> list[str]:
    parts = rel.split("/")[:-1]
    return ["/".join(parts[: i + 1]) for i in range(len(parts))]


def _clear(dest: Path) -> None:
    """Remove what an earlier ``make dist`` wrote (and nothing else)."""
    for name in MANAGED:
        path = dest / name
        if path.is_dir():
            shutil.rmtree(path)
        elif path.exists():
            path.unlink()
    for old in dest.glob("foilcosim-*.tar.gz"):
        old.unlink()


def build_dist(dest: Path, fmu_dir: Path = FMU_DIR, ssp_dir: Path = SSP_DIR,
               release: str | None = None) -> Path:
    """Write ``dest`` (FMUs, SSP archives, README.md, SHA256SUMS) and its archive; return it."""
    fmus, ssps = _inputs(fmu_dir, ssp_dir)
    check_consistent(fmus, ssps)
    release = release or project_version()
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    _clear(dest)
    files = []
    for sub, sources in (("fmus", fmus), ("ssp", ssps)):
        (dest / sub).mkdir()
        for src in sources:
            shutil.copyfile(src, dest / sub / src.name)
            files.append(f"{sub}/{src.name}")
    facts = [fmu_facts(dest / rel) for rel in files if rel.startswith("fmus/")]
    readme = render_readme(facts, [ssp_facts(dest / "ssp" / s.name) for s in ssps], release)
    (dest / "README.md").write_text(readme, encoding="utf-8")
    files.append("README.md")
    (dest / "SHA256SUMS").write_text(sha256sums(dest, files), encoding="utf-8")
    files.append("SHA256SUMS")
    top = f"foilcosim-{release}"
    return write_archive(dest, files, dest / f"{top}.tar.gz", top)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dest", type=Path, default=ROOT / "dist", help="output folder")
    parser.add_argument("--fmus", type=Path, default=FMU_DIR, help="folder of the FMUs")
    parser.add_argument("--ssp", type=Path, default=SSP_DIR, help="folder of the SSP archives")
    args = parser.parse_args(argv)
    try:
        archive = build_dist(args.dest, args.fmus, args.ssp)
    except DistError as exc:
        print(exc, file=sys.stderr)
        return 2
    size = sum(p.stat().st_size for p in args.dest.rglob("*") if p.is_file())
    print(f"wrote {args.dest}/ ({size / 1e6:.1f} MB) and {archive.name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
