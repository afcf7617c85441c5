lab=$1; a=$2; ov=$3; shift 3
for c in "$@"; do python /work/scratch/s7/clr7.py $a $c "$ov" 2>&1 | grep -v Warp | sed "s|^|$lab $(basename $a) |; s/'texture_psnr'.*'colour_map_deviation'/dev/"; done
