"""Feedback on every wait (cosim.phases): one line per phase with its time, a live line
on a terminal, nothing without a reporter."""

from __future__ import annotations

import io
import re
import time

import pytest
from conftest import network_model

import cosim.phases as phases
from cosim.cli import main
from cosim.phases import phase, reporting


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_without_a_reporter_a_phase_says_nothing(capsys):
    with phase("quiet"):
        pass
    assert capsys.readouterr() == ("", "")


def test_one_line_per_phase_with_its_time_when_not_a_terminal(monkeypatch):
    monkeypatch.setattr(phases, "MIN_LINE", 0.0)
    out = io.StringIO()
    with reporting(out) as rep:
        with phase("outer"):
            with phase("inner"):
                time.sleep(0.05)
    lines = out.getvalue().splitlines()
    assert [re.sub(r"[\d.]+ s$", "T", ln) for ln in lines] == ["  outer > inner: T",
                                                               "  outer: T"]
    (n1, s1), (n2, s2) = rep.times
    assert (n1, n2) == ("outer > inner", "outer") and 0.05 <= s1 <= s2
    assert "\r" not in out.getvalue()  # no live line in a log file


def test_short_phases_are_recorded_without_a_line():
    out = io.StringIO()
    with reporting(out) as rep:
        with phase("instant"):
            pass
    assert out.getvalue() == "" and rep.times[0][0] == "instant"


def test_a_terminal_sees_the_running_phase_and_its_seconds(monkeypatch):
    monkeypatch.setattr(phases, "REFRESH", 0.02)
    out = _Terminal()
    with reporting(out) as rep, phase("accuracy analysis"):
        time.sleep(0.2)
    text = out.getvalue()
    assert rep.live and "\r\033[K  accuracy analysis ... 0 s" in text
    # the live line is cleared; a phase under MIN_LINE leaves no line of its own
    assert text.endswith("\r\033[K")


def test_a_phase_that_fails_says_so_and_the_error_goes_on():
    out = io.StringIO()
    with pytest.raises(KeyboardInterrupt), reporting(out), phase("fit"):
        raise KeyboardInterrupt
    assert re.fullmatch(r"  fit: [\d.]+ s \(stopped\)\n", out.getvalue())


def test_build_fmus_reports_its_phases_on_stderr(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(phases, "MIN_LINE", 0.0)
    model = tmp_path / "m.json"
    network_model(3, 2)[0].to_json(model)
    assert main(["build-fmus", "--soil", str(model), "-o", str(tmp_path / "f"),
                 "--backend", "python"]) == 0
    err = capsys.readouterr().err
    for name in ("the plain importers' stable step", "accuracy analysis (the declared step)",
                 "python FMUs and the SSP", "fmpy validation"):
        assert re.search(rf"^  {re.escape(name)}: [\d.]+ s$", err, re.M), err
