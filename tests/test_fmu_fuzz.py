"""The native FMUs under random call sequences, with AddressSanitizer, UBSan and
LeakSanitizer (``tests/c/fmu_fuzz.c``).

Four FMUs — the soil and the platform, planar and six-DOF — each driven by a C host of
ours (no libpython) with seeded random sequences of all 44 ``fmi2`` functions on one to
three instances of either interface: value references in and out of range, NULL arrays,
NaN, infinite and huge values, zero, negative, huge, tiny and NaN steps and times, FMU
states handed between instances, serialized buffers truncated or corrupted.  The engines
and the host are compiled with ``-fsanitize=address,undefined``; any report (a read or
write outside a buffer, a use after free, a leak, undefined behaviour) fails the test, as
does a status outside the enumeration, fmi2Fatal, or a legal run that fails afterwards.
``bench/fuzz.py`` runs more sequences.
"""

from __future__ import annotations

import re
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from conftest import network_model
from fmpy import read_model_description

from cosim.fmubuild import build_rotor_fmu, build_soil_fmu
from cosim.master import platform_parameters
from cosim.nativebuild import compile_engine, find_compiler, fmi_include_dir
from ssi_kernel.platform import Platform
from ssi_kernel.rigid_platform import check_platform
from ssi_kernel.speed import run_up

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(find_compiler() is None or not sys.platform.startswith("linux"),
                                 reason="a C compiler and Linux (dlopen, the sanitizers)")]
FUZZ_SRC = Path(__file__).parent / "c" / "fmu_fuzz.c"
SANITIZE = ("-fsanitize=address,undefined,float-cast-overflow", "-fno-omit-frame-pointer", "-g")
SIX = ["ux", "uy", "uz", "rxL", "ryL", "rzL"]
#: sequences of 50 calls per FMU (the six-DOF platform's steps cost most)
SEQUENCES = {"soil": 2000, "soil-6dof": 2000, "platform": 2000, "platform-6dof": 1000}
CALLS = 50
ENV = {"ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0:detect_stack_use_after_return=1",
       "UBSAN_OPTIONS": "print_stacktrace=1:halt_on_error=1", "PATH": "/usr/bin:/bin"}


def fuzz_setup(d: Path) -> dict:
    """The sanitized host and, per FMU, the arguments it takes (library, GUID, URI,
    variables, states)."""
    exe = d / "fmu_fuzz"
    subprocess.run([find_compiler(), "-std=c99", "-Wall", "-Wextra", "-Werror", *SANITIZE,
                    f"-I{fmi_include_dir()}", str(FUZZ_SRC), "-o", str(exe), "-ldl", "-lm"],
                   check=True)
    m3 = network_model(3, 2)[0]
    m6 = network_model(6, 2, seed=3, dofs=SIX)[0]
    fmus = {"soil": build_soil_fmu(m3, d / "s3.fmu", backend="native"),
            "soil-6dof": build_soil_fmu(m6, d / "s6.fmu", backend="native"),
            "platform": build_rotor_fmu(m3.dofs, d / "p3.fmu",
                                        platform_parameters(Platform(), run_up()),
                                        backend="native"),
            "platform-6dof": build_rotor_fmu(SIX, d / "p6.fmu", platform_parameters(
                check_platform().scaled(5.0), run_up()), backend="native")}
    out = {}
    for key, fmu in fmus.items():
        unzipped = d / key
        with zipfile.ZipFile(fmu) as z:
            z.extractall(unzipped)
        md = read_model_description(str(fmu))
        lib = compile_engine("soil" if key.startswith("soil") else "platform",
                             extra_flags=SANITIZE)
        out[key] = [str(lib), md.guid, (unzipped / "resources").as_uri(),
                    str(len(md.modelVariables)), str(md.numberOfContinuousStates)]
    return {"exe": exe, "fmus": out}


def run_fuzz(setup: dict, sequences: dict, seed: int = 1, calls: int = CALLS) -> dict:
    """Every FMU's fuzzing run, two at a time (two cores): {key: (returncode, stdout,
    stderr)}; the output goes through files (a sanitizer's report can be long)."""
    procs, logs = {}, {}
    d = Path(setup["exe"]).parent
    for key, n in sequences.items():
        logs[key] = (open(d / f"{key}.out", "w+"), open(d / f"{key}.err", "w+"))
        procs[key] = subprocess.Popen(
            [str(setup["exe"]), *setup["fmus"][key], str(seed), str(n), str(calls)],
            stdout=logs[key][0], stderr=logs[key][1], text=True, env=ENV)
        if len(procs) % 2 == 0:
            for p in list(procs.values())[-2:]:
                p.wait()
    out = {}
    for key, p in procs.items():
        code = p.wait()
        texts = []
        for fh in logs[key]:
            fh.seek(0)
            texts.append(fh.read())
            fh.close()
        out[key] = (code, *texts)
    return out


def test_random_call_sequences_find_nothing_under_the_sanitizers(tmp_path):
    setup = fuzz_setup(tmp_path)
    results = run_fuzz(setup, SEQUENCES)
    for key, (code, out, err) in results.items():
        assert code == 0, f"{key}: exit {code}\n{out}\n{err[-4000:]}"
        for bad in ("AddressSanitizer", "LeakSanitizer", "runtime error"):
            assert bad not in err, f"{key}: {err[-4000:]}"
        m = re.search(r"calls (\d+) statuses OK (\d+) W \d+ D \d+ E (\d+) F 0 other 0", out)
        assert m and "final ok" in out, f"{key}: {out}"
        calls, ok, _ = map(int, m.groups())
        # the sequences reach the deeper states: a good share of the calls is taken
        assert calls >= SEQUENCES[key] * CALLS and ok >= 0.15 * calls, (key, out)
