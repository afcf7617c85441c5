"""Session 19's rates_paper.py (same arguments) with every fit's colour maps started as env
COLOUR_INIT says (default overlap): the case's overrides, which every bench fit applies.
usage: python3 rates_paper_overlap.py OUT.jsonl ASSET|default SETTING [SETTING ...]"""
import os, runpy, sys
from functools import wraps

from warptex import bench_quality as bq

_case = bq.quality_case


@wraps(_case)
def quality_case(*args, overrides=None, **kwargs):
    return _case(*args, overrides={**(overrides or {}), "colour_init": os.environ.get("COLOUR_INIT", "overlap")}, **kwargs)


bq.quality_case = quality_case
here = os.path.dirname(os.path.abspath(__file__))
sys.argv[0] = os.path.join(here, "..", "..", "session19", "experiments", "rates_paper.py")
runpy.run_path(sys.argv[0], run_name="__main__")
