"""Table 1 (quick) with the session-5 colour model, to hold the speed changes' kernels to the
session-5 figures (docs/results/session5/table1.md)."""
import sys, json, functools
import warp as wp
wp.config.quiet = True
import warptex.bench as bench
from warptex.config import preset as _preset
old = len(sys.argv) > 1 and sys.argv[1] == "old"
if old:
    bench.preset = functools.partial(_preset, colour_offset=True, colour_shrinkage=0.05)
rows = bench.suite_table1(bench.SIZES["quick"], "cpu", with_flip=False)
for r in rows if isinstance(rows, list) else rows[0]:
    print({k: (round(v, 3) if isinstance(v, float) else v) for k, v in r.items() if k in ("method", "train_psnr_masked", "heldout_psnr_masked", "texture_psnr")}, flush=True)
