"""Which of the quick size's two differences from the medium size decides the best texture rate:
the views (12 against 24) or the image size (128^2 against 512^2)? Adds two sizes to the quality
suites, "v24" (the quick size with 24 views) and "r256" (the quick size with 256^2 views), then
runs session 24's std_overrides.py (same arguments, env OVERRIDES / BOTH) with them.
usage: OVERRIDES=... BOTH=0 python3 factor.py DEVICE v24|r256 SEEDS ASSET..."""
import os, runpy, sys

from warptex import bench_quality as bq

bq.QUALITY_SIZES["v24"] = bq.QualitySize(256, 24, 128, 4)
bq.QUALITY_SIZES["r256"] = bq.QualitySize(256, 12, 256, 4)
here = os.path.dirname(os.path.abspath(__file__))
sys.argv[0] = os.path.join(here, "..", "..", "session24", "experiments", "std_overrides.py")
runpy.run_path(sys.argv[0], run_name="__main__")
