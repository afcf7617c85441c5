import warp as wp; wp.config.quiet = True
from warptex.bench import make, run, SIZES
size = SIZES["quick"]
renderer, case = make(size, "cpu")
for ov in ({}, {"colour_correction": False}):
    r = run(case, "deformation", size, "cpu", with_flip=False, **ov)
    print("deformation", ov, "train %.2f held %.2f" % (r["train_psnr_masked"], r["heldout_psnr_masked"]), flush=True)
