"""examples/notebook.ipynb executes top to bottom in a Jupyter kernel (nbclient + ipykernel, the
dev extra; local ZeroMQ sockets only, no network), writes its figure and prints its table."""

from __future__ import annotations

from pathlib import Path

import pytest

NOTEBOOK = Path(__file__).resolve().parents[2] / "examples" / "notebook.ipynb"


@pytest.mark.fmu
def test_example_notebook_executes(fmu_dir, tmp_path):
    import nbclient
    import nbformat

    nb = nbformat.read(NOTEBOOK, as_version=4)
    nbformat.validate(nb)
    nbclient.NotebookClient(nb, timeout=600, kernel_name="python3",
                            resources={"metadata": {"path": str(tmp_path)}}).execute()
    text = "\n".join(
        o.get("text", "") + str(o.get("data", {}).get("text/plain", ""))
        for c in nb.cells if c.cell_type == "code" for o in c.outputs)
    assert "ok afontsmc chi=60deg Hs=1.5m seed=0 stop=5s paper" in text
    assert "heave_rmse [mm]" in text and "AFONTSMC / TSMC flap_rate_rms [deg/s]" in text
    assert not [o for c in nb.cells if c.cell_type == "code" for o in c.outputs
                if o.output_type == "error"]
    png = tmp_path / "closed_loop.png"
    assert png.is_file() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
