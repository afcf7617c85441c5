"""cProfile of the speed suite's timed fresh run (paper workload at R^2 views, S steps, CPU)."""
import cProfile, pstats, sys
from dataclasses import replace
from warptex import bench
R = int(sys.argv[1]); steps = int(sys.argv[2])
size = replace(bench.SIZES["paper"], resolution=R, steps=steps)
orig = bench._timed_fresh_run
def timed(*a, **k):
    pr = cProfile.Profile(); pr.enable()
    out = orig(*a, **k)
    pr.disable()
    st = pstats.Stats(pr); st.sort_stats("tottime").print_stats(30)
    st.sort_stats("cumtime").print_stats(60)
    raise SystemExit
bench._timed_fresh_run = timed
bench.suite_speed(size, "cpu", repeats=1, with_flip=False)
