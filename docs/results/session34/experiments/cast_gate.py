"""cast_oracle.py with the full colour maps' bar lowered in the views whose overlap start departs
from the identity (a cast the targets alone show): env TAU (largest entry off the identity) and
CAST_GAIN (their colour_min_cross_gain). usage: TAU=.. CAST_GAIN=.. cast_gate.py ASSET KIND MODE"""
import os, runpy, sys
import numpy as np
from warptex import colour

tau, gain = float(os.environ.get("TAU", "0.02")), float(os.environ.get("CAST_GAIN", "0.05"))
orig = colour.ViewColourTransforms.start_from


def start_from(self, transforms):
    orig(self, transforms)
    off = np.abs(self.current - np.eye(3, 4)[None]).max((1, 2))
    self.min_cross_gain = np.where(off > tau, gain, float(np.max(self.min_cross_gain)))


colour.ViewColourTransforms.start_from = start_from
sys.argv = [os.path.join(os.path.dirname(os.path.abspath(__file__)), "../../session33/experiments/cast_oracle.py")] + sys.argv[1:]
runpy.run_path(sys.argv[0], run_name="__main__")
