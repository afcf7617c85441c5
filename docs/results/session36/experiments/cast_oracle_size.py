"""Session 36: session 33's cast_oracle.py (same arguments and JSON lines) at another size and
device: env SIZE (a bench_quality.QUALITY_SIZES name, default medium) and DEVICE (default cuda)
replace the quick size and the CPU it hard-codes."""
import os
import runpy

from warptex import bench_quality as bq

_quality_case = bq.quality_case


def quality_case(asset, size, device, *args, **kwargs):
    return _quality_case(asset, bq.QUALITY_SIZES[os.environ.get("SIZE", "medium")], os.environ.get("DEVICE", "cuda"),
                         *args, **kwargs)


bq.quality_case = quality_case
runpy.run_path(os.path.join(os.path.dirname(os.path.abspath(__file__)), "../../session33/experiments/cast_oracle.py"),
               run_name="__main__")
