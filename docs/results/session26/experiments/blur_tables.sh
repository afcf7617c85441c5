# Session 26: the quick-size tables with texture_gradient_blur = 4 as the robust presets' default
# (with_overrides.py; plain, paper, deformation and single_phase pinned at 0: the clean + mattes runs
# pinned plain and paper only), on the 2-core CPU, two lanes side by side.
# Run from /tmp with a frozen copy of the package on PYTHONPATH (the session's recipe). Each bench
# writes its JSON after every suite, so a lane stopped early keeps what it finished.
# usage: bash blur_tables.sh LANE   (a: rates x5, colour, lighting; b: clean+mattes, misalign, hallucinate,
#        starts; c: table1, eps, grid, views, gap, init, normal_maps; colour on Suzanne was stopped)
R=/work/main; X=$R/docs/results/session26; O=$X/blur; L=/tmp/s26logs
W="python3 $X/experiments/with_overrides.py bench"; export OVERRIDES='{"texture_gradient_blur": 4}'
S=$R/.assets/spot/spot.obj; Z=$R/.assets/suzanne/Suzanne.gltf; T=$R/.assets/torus/torus.obj; V=$R/.assets/vase/vase.obj
case $1 in
a)
   $W --suite rates --draws 3 --quiet --out $O/rates_default.json > $L/rates_default.log 2>&1
   $W $S --suite rates --draws 3 --quiet --out $O/rates_spot.json > $L/rates_spot.log 2>&1
   $W $Z --suite rates --draws 3 --quiet --out $O/rates_suzanne.json > $L/rates_suzanne.log 2>&1
   $W $T --suite rates --draws 3 --quiet --out $O/rates_torus.json > $L/rates_torus.log 2>&1
   $W $V --suite rates --draws 3 --quiet --out $O/rates_vase.json > $L/rates_vase.log 2>&1
   $W --suite colour --draws 3 --quiet --out $O/colour_default.json > $L/colour_default.log 2>&1
   $W --suite lighting --quiet --out $O/lighting_default.json > $L/lighting.log 2>&1
   $W $Z --suite colour --draws 3 --quiet --out $O/colour_suzanne.json > $L/colour_suzanne.log 2>&1;;
b)
   $W $S $Z --suite clean,mattes --quiet --out $O/cmp_spot_suzanne.json > $L/cmp_sz.log 2>&1
   $W --suite clean,mattes --quiet --out $O/cmp_default.json > $L/cmp_default.log 2>&1
   $W --suite misalign --quiet --out $O/mis_default.json > $L/mis_default.log 2>&1
   $W $S --suite misalign --quiet --out $O/mis_spot.json > $L/mis_spot.log 2>&1
   $W $Z --suite misalign --quiet --out $O/mis_suzanne.json > $L/mis_suzanne.log 2>&1
   $W --suite hallucinate --quiet --out $O/hal_default.json > $L/hal_default.log 2>&1
   $W $Z --suite hallucinate --quiet --out $O/hal_suzanne.json > $L/hal_suzanne.log 2>&1
   $W $S --suite hallucinate --quiet --out $O/hal_spot.json > $L/hal_spot.log 2>&1
   $W default $S $Z --suite starts --quiet --out $O/starts.json > $L/starts.log 2>&1;;
c)
   for s in table1 eps grid views gap init normal_maps; do $W --suite $s --quiet --out $O/${s}_default.json > $L/$s.log 2>&1; done;;
esac
