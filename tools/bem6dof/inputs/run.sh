#!/bin/bash
# usage: run.sh DAT  (runs MultiFEBE on one core, niced, logs wall time)
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1
d=$(dirname "$1"); f=$(basename "$1")
cd "$d" && /usr/bin/time -v nice -n 19 /work/bem6/build/multifebe -i "$f" -b 2 > "$f.log" 2> "$f.time"
