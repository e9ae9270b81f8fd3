#!/bin/bash
# like queue_runner2.sh, queue file from $Q (two runners on two queues side by side)
cd /work/bem6/runs/prod
i=0
while true; do
  i=$((i+1))
  line=$(sed -n "${i}p" $Q)
  [ -z "$line" ] && break
  set -- $line; soil=$1; case=$2; tag=$3; shift 3
  [ "$soil" = "#" ] && continue
  name=${soil}_${case}_${tag}
  python3 /work/bem6/inputs/gen_dat.py $soil $case ../meshes/$soil.msh $name.dat "$@"
  case $soil in q6*) ;; *) sed -i "s/^\[settings\]/[settings]\nqsi_relative_error = 1e-3/" $name.dat;; esac
  echo "$(date +%T) start $name $*" >> $Q.log
  /work/bem6/inputs/run.sh /work/bem6/runs/prod/$name.dat
  echo "$(date +%T) end $name rc=$? $(grep Elapsed $name.dat.time | awk '{print $NF}')" >> $Q.log
done
echo "$(date +%T) queue empty" >> $Q.log
