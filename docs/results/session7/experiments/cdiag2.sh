# usage: cdiag2.sh LABEL asset cases...   (env passes through)
lab=$1; a=$2; shift 2
for c in "$@"; do python /work/scratch/s7/clr7.py $a $c '{}' 2>&1 | grep -v Warp | sed "s|^|$lab $(basename $a) |"; done
