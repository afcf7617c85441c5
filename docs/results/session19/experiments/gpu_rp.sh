#!/usr/bin/env bash
# usage (from /tmp, after the install): bash ROOT/.gpu/rp.sh ROOT TAG LIMIT ASSET SPEC...
ROOT=$1; TAG=$2; LIM=$3; ASSET=$4; shift 4
D=$OUT/$TAG; mkdir -p $D
case $ASSET in spot) A=$ROOT/.assets/spot/spot.obj;; suzanne) A=$ROOT/.assets/suzanne/Suzanne.gltf;; *) A=default;; esac
nvidia-smi -L > $D/device.txt
timeout $LIM python3 $ROOT/docs/results/session19/experiments/rates_paper.py $D/rates_$ASSET.jsonl $A "$@" > $D/rates_$ASSET.log 2>&1
echo "rc $?" >> $D/rates_$ASSET.log
grep -v "^Module\|^Warp" $D/rates_$ASSET.log | tail -25
