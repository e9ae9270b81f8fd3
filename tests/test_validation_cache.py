"""``cosim.fmubuild.validate``: fmpy's checks of an FMU, the variable names' grammar
remembered per list of names (the rest is checked every time)."""

from __future__ import annotations

import zipfile

from conftest import network_model

from cosim.fmubuild import build_soil_fmu, validate


def _rewritten(src, dst, old: str, new: str):
    """A copy of the FMU ``src`` with ``old`` replaced once by ``new`` in its
    modelDescription.xml."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                text = data.decode()
                assert old in text
                data = text.replace(old, new, 1).encode()
            zout.writestr(item, data)
    return dst


def test_a_remembered_list_of_names_still_gets_every_other_check(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    fmu = build_soil_fmu(network_model(3, 2)[0], tmp_path / "S.fmu", backend="python")
    marks = tmp_path / "cache" / "ssi-cosim" / "validated-names"
    assert validate(fmu) == [] and len(list(marks.iterdir())) == 1  # checked, remembered
    assert validate(fmu) == []  # the same names: the grammar is not run again
    # the same names with a parameter made continuous (fmpy: an illegal combination)
    bad = _rewritten(fmu, tmp_path / "bad.fmu", 'causality="parameter" variability="tunable"',
                     'causality="parameter" variability="continuous"')
    problems = validate(bad)
    assert problems and any("interface_step" in p for p in problems), problems
    # a name outside fmpy's grammar: a new list of names, checked in full
    odd = _rewritten(fmu, tmp_path / "odd.fmu", 'name="interface_step"',
                     'name="interface step]"')
    problems = validate(odd)
    assert any("interface step]" in p for p in problems), problems
    assert len(list(marks.iterdir())) == 1  # a list that fails is not remembered


def test_a_cache_that_cannot_be_written_costs_time_only(tmp_path, monkeypatch):
    (tmp_path / "ro").write_text("a file where the cache folder would be")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "ro"))
    fmu = build_soil_fmu(network_model(3, 2)[0], tmp_path / "S.fmu", backend="python")
    assert validate(fmu) == [] and validate(fmu) == []
