"""Where a paper-size job's time goes outside the optimizer: cProfile of `warptex optimize` (2 steps, CPU)."""
import cProfile, pstats, sys, time
from pathlib import Path
sys.path.insert(0, "/work/main/examples")
import batch_throughput as bt
size = dict(bt.SIZES["paper"])
t0 = time.time()
asset, cams = bt.make_dataset(Path("/tmp/prof/data-paper"), size, "cpu")
print("dataset", time.time() - t0, flush=True)
from warptex.cli import main
pr = cProfile.Profile(); pr.enable()
t0 = time.time()
rc = main(["optimize", str(asset), "--cameras", str(cams), "--steps", "2", "--out", "/tmp/prof/out-%d" % time.time(), "--quiet", "--device", "cpu"])
print("optimize rc", rc, time.time() - t0, flush=True)
pr.disable()
st = pstats.Stats(pr); st.sort_stats("cumtime").print_stats(70)
