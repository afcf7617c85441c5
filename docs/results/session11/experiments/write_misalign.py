import json, subprocess
R = "/work/main/docs/results/session11/"
S10 = "/work/main/docs/results/session10/"
def rows(f):
    s = json.load(open(f))["suites"]
    return {r["method"]: r for v in s.values() for r in v["rows"]}
names = (("bundled", "bundled"), ("Spot", "spot"), ("Suzanne", "suzanne"))
new = {a: rows(R + f"misalign_{f}.json") for a, f in names}
old = {a: rows(S10 + f"misalign_{f}.json") for a, f in names}
P = lambda d, k: d[k]["train_psnr_masked"]
trip = lambda d, kind: " / ".join(f"{P(d, f'multiphase, {kind} {px} px'):.2f}" for px in (2, 4, 8))
rec = lambda kind, assets=None: [new[a][f"multiphase, {kind} {px} px"]["grid_recovery"] for a in (assets or new) for px in (2, 4, 8)]
pct = lambda xs: f"{100 * min(xs):.0f}-{100 * max(xs):.0f}%"
gain = [P(new[a], f"multiphase, {k} {px} px") - P(new[a], f"uncertainty, {k} {px} px") for k in ("elastic", "rigid", "zoom", "roll") for a in new for px in (4, 8)]
dd = lambda kind: [P(new[a], f"multiphase, {kind} {px} px") - P(old[a], f"multiphase, {kind} {px} px") for a in new for px in (2, 4, 8)]
rng = lambda xs: f"{min(xs):+.2f} to {max(xs):+.2f}"
table = subprocess.run(["python", "/work/scratch/s11/tables11.py"], capture_output=True, text=True).stdout.split("\n\n")[0].strip()
low = [P(new[a], f"multiphase, {k} {px} px") for a in new for k in ("rigid", "roll") for px in (2, 4, 8)]
text = f"""**Misalignment only**, train PSNR uncertainty-only / multiphase, and the share of the
displacement the grids and cameras recovered (1 - rms(grid - true displacement) / rms(true
displacement) over the object; the grids include what moved into the cameras). Re-run in
session 11 (`docs/results/session11/misalign_*.json`). Besides the benchmark's elastic warp,
the views are drawn off their cameras and rendered sharp, as a generative model's misaligned
view is: shifted (the principal point moved, a random direction per view), zoomed (the focal
lengths scaled) or turned in the image plane (the camera rolled about its viewing axis), zoom
and turn sized so that the object's farthest pixel moves by the given amount, in or out and
either way per view.

{table}

**Elastic warps** (session 11, `grid_outline_blur`, docs/method.md "Deformation grids"): the
finest level of the grids now compares the rendering and the target over black, lightly blurred
(0.5 px), as the coarse levels do, so the object's outline keeps anchoring each view's warp.
Against session 10 the elastic rows gained {rng(dd('elastic'))} dB (2 / 4 / 8 px: bundled
{trip(old['bundled'], 'elastic')} -> {trip(new['bundled'], 'elastic')}, Spot {trip(old['Spot'], 'elastic')} ->
{trip(new['Spot'], 'elastic')}, Suzanne {trip(old['Suzanne'], 'elastic')} -> {trip(new['Suzanne'], 'elastic')}), and their
recovery went from {pct([old[a][f"multiphase, elastic {px} px"]["grid_recovery"] for a in old for px in (2, 4, 8)])} to {pct(rec('elastic'))}
({pct(rec('elastic', ['Spot', 'Suzanne']))} on Spot and Suzanne, {pct(rec('elastic', ['bundled']))} on the bundled asset).
What had held them at about half (`docs/results/session11/experiments/`): the texture, fitted to
every view, sits where the views' warps average, and each view's grid aligned its target to that
texture. Held at the true texture, the same grids recovered 70-82%; with 24 or 36 views instead
of 12 (the average then nearer the truth), 73-78% at 4 px. The comparison over black sees the
silhouette, which does not move with the texture. A matte eroded or dilated by background
removal would move that outline by a pixel all round and read as a warp (clean colours, mask
eroded by 1 px: bundled 47.13 -> 30.16 dB): the erosion the views share is measured first and
the targets are cut out with their mattes moved back by it (`warptex/matte.py`); see the mattes
below.

**Views off their cameras** are reframed on their silhouettes before the first step (session
10, `reframe_silhouettes`): the centroids give the shift, then a Gauss-Newton fit on the blurred
outlines adds a zoom and a roll about the principal point, with an erosion of the outline as a
nuisance parameter, wherever the outline tells them from an eroded or dilated matte. The
texture then fits sharp, aligned renders from the flat start on. The cameras and grids recover
{pct(rec('rigid'))} of the shifts, {pct(rec('roll'))} of the turns and {pct(rec('zoom', ['Spot', 'Suzanne']))} of the zooms on Spot and
Suzanne; the bundled asset's round outline cannot tell a zoom from an erosion, so its zoomed
views stay with the grids ({pct(rec('zoom', ['bundled']))}; at 8 px the coarsest grid's basin ends). Against session 10
these rows moved by {rng(dd('rigid'))} dB (shifted), {rng(dd('roll'))} (turned) and {rng(dd('zoom'))} (zoomed), all
at {min(low):.0f}-{max(low):.0f} dB for the shifted and turned rows: the lightly blurred comparison
is a little less exact than the sharp one there. The clean rows and the uncertainty-only rows
equal session 10's to the last digit. Multiphase beats uncertainty-only by {min(gain):.2f}-{max(gain):.1f} dB in
every row at 4 and 8 px on all three assets.

Session 9's changes to the grids stay (docs/method.md "Deformation grids"): the coarse levels
align blurred images, outline included (`grid_coarse_blur`, 3), with a stricter gate there
(`grid_coarse_min_explained`, 0.5), and views whose grid is nearly one shift move it into their
cameras at 40% and 70% of the steps (`recentre_cameras`). At 128 px these misalignments are
1.6-6% of the side; issue 10 asks for them at 512 px (medium size), where 8 px is what 2 px is
here; the medium-size rows measured on the CPU are below.
"""
p = "/work/main/README.md"
s = open(p).read()
a = s.index("**Misalignment only**")
b = s.index("**Hallucinated regions**")
s = s[:a] + text + "\n" + s[b:]
open(p, "w").write(s)
print(text)
