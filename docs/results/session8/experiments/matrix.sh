# matrix.sh LABEL '{overrides}' [START] : 10 cases x 3 assets on 2 cores -> m_LABEL.log
lab=$1; ov=$2; st=${3:-flat}; A=/work/main/.assets
. /work/venv/bin/activate
jobs=()
for a in default $A/spot/spot.obj $A/suzanne/Suzanne.gltf; do for c in clean box10 box30 box50 paste50 std hue mixed elastic4 rigid4; do jobs+=("$a $c"); done; done
printf '%s\n' "${jobs[@]}" | xargs -P 2 -L 1 bash -c 'python /work/scratch/s8/run8.py $0 $1 '"'$ov'"' '"$st"' 2>&1 | grep -v Warp | sed "s|^|'"$lab"' $(basename $0) |"' > m_$lab.log
