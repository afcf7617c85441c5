import sys, json, time
from warptex.bench_quality import run_quality_suite, quality_table
suite, asset, over = sys.argv[1], sys.argv[2], eval(sys.argv[3])
t = time.time()
rows = run_quality_suite(suite, "quick", "cpu", None if asset == "default" else asset, overrides=over)
print(suite, asset, over, f"{time.time()-t:.0f}s")
print(quality_table(rows))
