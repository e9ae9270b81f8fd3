"""A full disk: every output either complete or absent, and the error names its file.

The outputs go to a small tmpfs (mounted by the test, which needs the right to mount;
skipped with the reason otherwise) that holds the two FMUs but not the SSP that contains
copies of both.  Before 2026-12-25 `cosim build-fmus` left a truncated, unreadable
``system.ssp`` beside the FMUs and said ``error: : No space left on device``.
"""

from __future__ import annotations

import subprocess
import zipfile

import pytest
from conftest import network_model

from cosim.cli import main

pytestmark = pytest.mark.slow  # an FMU build


@pytest.fixture
def small_disk(tmp_path):
    mnt = tmp_path / "small"
    mnt.mkdir()
    res = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=256k", "tmpfs", str(mnt)],
                         capture_output=True, text=True)
    if res.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here ({res.stderr.strip() or 'no right'})")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", str(mnt)], check=False)


def test_build_fmus_on_a_full_disk_names_the_file_and_leaves_nothing_half_written(
        small_disk, tmp_path, capsys):
    model = tmp_path / "m.json"
    network_model(3, 2)[0].to_json(model)
    out = small_disk / "fmus"
    assert main(["build-fmus", "--soil", str(model), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "No space left on device" in err and str(out / "system.ssp") in err, err
    names = sorted(p.name for p in out.iterdir())
    assert names == ["RotorPlatform.fmu", "SoilImpedance.fmu"], names  # no .tmp, no SSP
    for name in names:  # what is there is whole
        with zipfile.ZipFile(out / name) as z:
            assert z.testzip() is None and "modelDescription.xml" in z.namelist()


def test_simulate_on_a_full_disk_names_the_file_and_keeps_no_truncated_result(
        small_disk, tmp_path, capsys):
    """The results CSV (7.5 MB) cannot fit: refused before the run (the free space is
    checked); forced with --allow-large, it outgrows the disk during the run and the
    error names the file the rows were going to; the result file is not written."""
    model = tmp_path / "m.json"
    network_model(3, 2)[0].to_json(model)
    out = small_disk / "r.csv"
    run = ["simulate", "--soil", str(model), "--mode", "monolithic", "--beta0", "30",
           "--t-end", "30", "-o", str(out)]
    assert main(run) == 2
    assert "free there" in capsys.readouterr().err
    assert main(run + ["--allow-large"]) == 2
    err = capsys.readouterr().err
    assert "No space left on device" in err and "r.partial.csv" in err, err
    assert not out.exists()
