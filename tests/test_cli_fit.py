"""The ``cosim fit``, ``cosim datasets`` and ``cosim dataset`` commands end to end."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cosim.cli import main
from soil_fmu import datasets
from soil_fmu.model import SoilModel
from soil_fmu.tables import read_table


def test_datasets_lists_every_builtin(capsys):
    assert main(["datasets"]) == 0
    out = capsys.readouterr().out
    for name in datasets.names():
        assert name in out


def test_dataset_writes_csv_and_plot(tmp_path):
    csv, png = tmp_path / "s.csv", tmp_path / "s.png"
    assert main(["dataset", "stratum", "-o", str(csv), "--plot", str(png)]) == 0
    t = read_table(csv)
    assert len(t) == 41 and png.stat().st_size > 10000


@pytest.mark.parametrize("method", ["pade", "vf"])
def test_fit_dimensionless_table_both_blocks(tmp_path, method, capsys):
    csv = tmp_path / "h.csv"
    datasets.get("halfspace").load().to_csv(csv)
    out, png = tmp_path / "m.json", tmp_path / "m.png"
    rc = main(["fit", str(csv), "-o", str(out), "--method", method, "--order", "6",
               "--es", "2.5e6", "--diameter", "2", "--cs", "400", "--refit", "--plot",
               str(png)] + (["--force"] if method == "pade" else []))
    assert rc == 0
    text = capsys.readouterr().out
    assert "Re max" in text and "rel RMS" in text
    model = SoilModel.from_json(out)
    assert model.dofs == ["w", "u", "phiL"] and model.is_stable()
    assert model.n_states == 6 + 12
    meta = json.loads(out.read_text())["metadata"]
    assert meta["method"] == method
    assert {"errors", "passivity", "deflated_eigenvalues"} <= set(meta["blocks"][0])
    assert png.stat().st_size > 10000


def test_fit_si_table_scalar_only(tmp_path):
    om = np.linspace(1.0, 200.0, 50)
    s = 1j * om
    K = 1e8 + 2e5 * s + 3e6 * (s / 50) / (1 + s / 50)  # one pole at -50 rad/s
    csv = tmp_path / "z.csv"
    lines = ["omega,zz_re,zz_im"] + [f"{w:.17g},{k.real:.17g},{k.imag:.17g}"
                                     for w, k in zip(om, K)]
    csv.write_text("\n".join(lines) + "\n")
    out = tmp_path / "z.json"
    assert main(["fit", str(csv), "-o", str(out), "--order", "1"]) == 0
    m = SoilModel.from_json(out)
    assert m.dofs == ["w"]
    assert np.allclose(m.poles(), [-50.0], rtol=1e-9)
    assert np.allclose(m.frequency_response(om)[:, 0, 0], K, rtol=1e-10)


def test_fit_bad_table_exits_with_a_one_line_error(tmp_path, capsys):
    csv = tmp_path / "bad.csv"
    csv.write_text("a0,zz_re,zz_im\n0.1,1,x\n")
    assert main(["fit", str(csv), "-o", str(tmp_path / "m.json"), "--es", "1", "--diameter",
                 "1", "--cs", "1"]) == 2
    err = capsys.readouterr().err
    assert "bad.csv, line 2, column 'zz_im'" in err and "Traceback" not in err


def test_fit_dimensionless_without_conversion_explains(tmp_path, capsys):
    csv = tmp_path / "h.csv"
    datasets.get("halfspace").load().to_csv(csv)
    assert main(["fit", str(csv), "-o", str(tmp_path / "m.json")]) == 2
    assert "--es" in capsys.readouterr().err


def test_unstable_model_not_written_without_flag(tmp_path, capsys):
    out = tmp_path / "m.json"
    rc = main(["fit", "halfspace", "-o", str(out), "--method", "pade", "--no-deflate",
               "--order", "7"])
    assert rc == 2 and not out.exists()
    assert "unstable" in capsys.readouterr().err
    rc = main(["fit", "halfspace", "-o", str(out), "--method", "pade", "--no-deflate",
               "--order", "7", "--allow-unstable"])
    assert rc == 0 and out.exists()
    assert not SoilModel.from_json(out, allow_unstable=True).is_stable()


@pytest.mark.slow
def test_fit_report_has_the_response_check(tmp_path, capsys):
    """The fit report tells what an engineer checks first — K(0) against the table per
    entry, the worst local error over every entry, the errors by band around the first
    mode — and ends with the response check; --plot writes its figure; the platform
    options change the platform of the check."""
    fig = tmp_path / "fit.png"
    assert main(["fit", "stratum", "-o", str(tmp_path / "m.json"), "--plot", str(fig)]) == 0
    out = capsys.readouterr().out
    assert "response check: the steady-state unbalance response of the paper's" in out
    assert "u     peak" in out and "operating range" in out
    assert "static stiffness K(0)" in out and "worst local relative error over every" in out
    assert "below the first mode" in out and "around it" in out
    assert (tmp_path / "fit_response.png").stat().st_size > 10000 and fig.exists()
    assert main(["fit", "stratum", "-o", str(tmp_path / "h.json"), "--m-f", "30000",
                 "--order", "7"]) == 0
    heavy = capsys.readouterr().out
    line = next(ln for ln in heavy.splitlines() if ln.startswith("  u     peak"))
    assert line != next(ln for ln in out.splitlines() if ln.startswith("  u     peak"))
