# session 7's hexp.py (../../session7/experiments/hexp.py) with NV training views (default 12) at the quick size's
# other settings: NV=36 python hexpv.py default 0.5 box flat multiphase '{"inlier_quantile":0.25,...}'
import os, runpy, sys
from warptex import bench_quality
from warptex.bench_quality import QualitySize

bench_quality.QUALITY_SIZES["quick"] = QualitySize(256, int(os.environ.get("NV", "12")), 128, 4)
runpy.run_path(os.path.join(os.path.dirname(__file__), "../../session7/experiments/hexp.py"), run_name="__main__")
