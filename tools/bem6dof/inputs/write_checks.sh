#!/bin/bash
# regenerate CSVs and CHECKS.md
cd /work/bem6
{
  cat inputs/checks_head.md
  echo; echo "## Precision, mesh and label checks"; echo
  python3 inputs/checks_extra.py
  echo; echo "## Wall time per frequency per load case (one core, nice 10, machine shared with other jobs)"; echo
  echo '```'
  python3 inputs/make_csv.py stratum
  python3 inputs/make_csv.py halfspace
  echo "validation (stratum ux, a0=0.5): default precision 163 s total run (assembly 140 s), qsi 1e-3 104 s; half-space refined mesh (1368 triangles) 264 s"
  echo '```'
  echo; echo "## Per-soil tables (deliverable CSVs)"; echo
  python3 inputs/checks.py
} > CHECKS.md
