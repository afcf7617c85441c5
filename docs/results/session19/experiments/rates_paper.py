"""Issue 10 point 1 at the paper's size, in pieces that fit one device call: the rates suite's
settings (warptex/bench_quality.suite_rates, one draw of the standard corruption) run one at a
time, each row printed and appended to a JSON-lines file as it ends, so a call cut off keeps
what it finished.  usage: python3 rates_paper.py OUT.jsonl ASSET|default SETTING [SETTING ...]
SETTING: m:LABEL (multiphase, standard corruption seed 0) or p:LABEL (plain, clean targets),
LABEL: defaults | LR/DECAY (e.g. 4e-2/1)."""
import json, os, sys, time

from warptex import bench_quality as bq

out, asset, specs = sys.argv[1], sys.argv[2], sys.argv[3:]
t0 = time.perf_counter()
case = bq.quality_case(None if asset == "default" else asset, bq.QUALITY_SIZES[os.environ.get("SIZE", "paper")],
                       os.environ.get("DEVICE", "cuda:0"))
print(f"case {time.perf_counter() - t0:.1f} s", flush=True)
corrupted = None
for spec in specs:
    kind, label = spec.split(":")
    rates = {} if label == "defaults" else dict(zip(("texture_lr", "lr_decay"), map(float, label.split("/"))))
    t1 = time.perf_counter()
    if kind == "m":
        if corrupted is None:
            corrupted = bq._standard_corruption(case, int(os.environ.get("SEED", "0")))
        tgt, msk, d = corrupted
        row = bq.fit(case, "multiphase", tgt, msk, displacement=d, label=f"multiphase {label}", **rates)
    else:
        row = bq.fit(case, "plain", label=f"plain {label}", **rates)
    row["asset"], row["total_s"], row["seed"] = asset, time.perf_counter() - t1, int(os.environ.get("SEED", "0"))
    print(f"ROW {row['method']:28s} train {row['train_psnr_masked']:.2f} held {row['heldout_psnr_masked']:.2f} "
          f"tex {row['texture_psnr']:.2f} fit {row['wall_s']:.1f} s total {row['total_s']:.1f} s", flush=True)
    with open(out, "a") as f:
        f.write(json.dumps({k: (float(v) if hasattr(v, "__float__") and not isinstance(v, (str, bool)) else v)
                            for k, v in row.items() if not isinstance(v, (list, dict))}) + "\n")
