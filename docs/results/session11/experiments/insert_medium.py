import subprocess
out = subprocess.run(["python", "/work/scratch/s11/write_medium.py"], capture_output=True, text=True).stdout
table = "\n".join(l for l in out.splitlines() if l.startswith("|"))
text = f"""**Medium size, on the CPU** (issue 10 asks for the misalignment rows at 512^2; no GPU machine
could be started): 24 x 512^2 views, the asset's map at 1024^2, otherwise as above, the
benchmark's elastic warp, train / held-out PSNR and recovery (`docs/results/session11/medium.md`,
`SIZE=medium experiments/run10.py`, 7-17 min a run on one core). Only the rows below were run:

{table}

Session 10's code on the bundled asset's 8 px row: 25.38 dB, 59% recovered
(`experiments/med_b_e8.log`). At this size 8 px is 1.6% of the side, what 2 px is at 128^2.

"""
p = "/work/main/README.md"; s = open(p).read()
b = s.index("**Mattes** (`--suite mattes`")
s = s[:b] + text + s[b:]
open(p, "w").write(s)
open("/work/main/docs/results/session11/medium.md", "w").write(
    "# Medium size (24 x 512^2, 1024^2 map, 400 steps), 2-core CPU, session 11's code\n\n"
    "`SIZE=medium python experiments/run10.py ASSET elasticN '{}' flat METHOD` (multiphase from flat; train / held-out PSNR, masked).\n\n"
    + table + "\n\nRaw lines (with wall times, one core each, two runs side by side): `experiments/r_medium.log`.\n")
print(text)
