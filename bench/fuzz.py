"""Benchmark: the native FMUs under longer random call sequences than the test's.

Reproduce:  python bench/fuzz.py                       (4 seeds x the test's sequences,
                                                         about 2 minutes on 2 cores)
            python bench/fuzz.py --seeds 10 --scale 3
            python bench/fuzz.py --valgrind            (also the unsanitized engines
                                                         under valgrind's memcheck, a
                                                         tenth of the sequences)

The same host, FMUs and checks as ``tests/test_fmu_fuzz.py`` (AddressSanitizer, UBSan,
LeakSanitizer; no status outside the enumeration, no fmi2Fatal, a legal run afterwards),
with seeds 1 .. ``--seeds`` and ``--scale`` times the test's sequences per FMU.  Prints
per FMU and seed the calls, how many were taken (fmi2OK) and refused (fmi2Error), the
time, and what the sanitizers (or valgrind) found.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
import test_fmu_fuzz as fuzz  # noqa: E402  (the test's host and FMUs)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=4, help="seeds 1 .. N (default 4)")
    ap.add_argument("--scale", type=float, default=1.0,
                    help="times the test's sequences per FMU (default 1)")
    ap.add_argument("--valgrind", action="store_true",
                    help="also run the plain engines under valgrind's memcheck")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        setup = fuzz.fuzz_setup(Path(tmp))
        seqs = {k: max(1, int(n * args.scale)) for k, n in fuzz.SEQUENCES.items()}
        print(f"# fuzzing the native FMUs, {time.strftime('%Y-%m-%d')}, {fuzz.CALLS} calls "
              "per sequence\n")
        print("| FMU | seed | sequences | calls | taken (OK) | refused (error) | time [s] | "
              "sanitizers |")
        print("|---|---|---|---|---|---|---|---|")
        total = 0
        for seed in range(1, args.seeds + 1):
            t0 = time.perf_counter()
            res = fuzz.run_fuzz(setup, seqs, seed=seed)
            dt = time.perf_counter() - t0
            for key, (code, out, err) in res.items():
                m = re.search(r"calls (\d+) statuses OK (\d+) W \d+ D \d+ E (\d+)", out)
                calls, ok, bad = m.groups() if m else ("?", "?", "?")
                found = [w for w in ("AddressSanitizer", "LeakSanitizer", "runtime error")
                         if w in err]
                verdict = "clean" if code == 0 and not found else (
                    f"exit {code}, " + ", ".join(found))
                total += int(calls) if m else 0
                print(f"| {key} | {seed} | {seqs[key]} | {calls} | {ok} | {bad} | "
                      f"{dt:.1f} (all four) | {verdict} |", flush=True)
        print(f"\n{total} calls in all")
        if args.valgrind:
            valgrind(setup, {k: max(1, n // 10) for k, n in seqs.items()})


def valgrind(setup: dict, seqs: dict) -> None:
    """The plain host and engines (as shipped in the FMU) under memcheck."""
    d = Path(setup["exe"]).parent
    plain = d / "fmu_fuzz_plain"
    subprocess.run([fuzz.find_compiler(), "-std=c99", "-O1", "-g",
                    f"-I{fuzz.fmi_include_dir()}", str(fuzz.FUZZ_SRC), "-o", str(plain),
                    "-ldl", "-lm"], check=True)
    print("\n| FMU | sequences | valgrind memcheck |\n|---|---|---|")
    for key, n in seqs.items():
        lib, *rest = setup["fmus"][key]
        (so,) = (d / key / "binaries" / "linux64").glob("*.so")
        res = subprocess.run(["valgrind", "--error-exitcode=9", "--leak-check=full",
                              "--errors-for-leak-kinds=definite", str(plain), str(so), *rest,
                              "1", str(n), str(fuzz.CALLS)], capture_output=True, text=True)
        summary = re.search(r"ERROR SUMMARY: (\d+) errors", res.stderr)
        print(f"| {key} | {n} | exit {res.returncode}, "
              f"{summary.group(0) if summary else res.stderr[-300:]} |", flush=True)


if __name__ == "__main__":
    main()
