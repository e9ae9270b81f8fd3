#!/bin/bash
# Sequential job runner: processes lines "soil case tag a0 a0 ..." of queue.txt in order
# (lines may be appended while it runs); one MultiFEBE process at a time, one core.
Q=/work/bem6/runs/prod/queue.txt
cd /work/bem6/runs/prod
i=${START_LINE:-0}
while true; do
  i=$((i+1))
  line=$(sed -n "${i}p" $Q)
  if [ -z "$line" ]; then sleep 5; line=$(sed -n "${i}p" $Q); [ -z "$line" ] && break; fi
  set -- $line; soil=$1; case=$2; tag=$3; shift 3
  [ "$soil" = "#" ] && continue
  name=${soil}_${case}_${tag}
  python3 /work/bem6/inputs/gen_dat.py $soil $case ../meshes/$soil.msh $name.dat "$@"
  case $soil in q6*) ;; *) sed -i "s/^\[settings\]/[settings]\nqsi_relative_error = 1e-3/" $name.dat;; esac
  echo "$(date +%T) start $name $*" >> runner.log
  /work/bem6/inputs/run.sh /work/bem6/runs/prod/$name.dat
  echo "$(date +%T) end $name rc=$? $(grep Elapsed $name.dat.time | awk '{print $NF}')" >> runner.log
done
echo "$(date +%T) queue empty" >> runner.log
