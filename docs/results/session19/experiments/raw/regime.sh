#!/usr/bin/env bash
# usage: regime.sh 'OVERRIDES' OUT ASSET...
OV=$1; O=$2; shift 2
for A in "$@"; do
  python hx.py $A multiphase "$OV" box50 box30 el4 rigid4 >> $O.log 2>&1
  grep RES $O.log > $O
done
