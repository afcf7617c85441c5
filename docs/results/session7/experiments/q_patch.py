import os, numpy as np
import warptex.estimator as est
Q = float(os.environ.get("REF_Q", "0.5"))
def ref(histogram, factor):
    from warptex.kernels.loss import HISTOGRAM_LOW
    counts = np.asarray(histogram, np.float64); out = np.zeros(len(counts), np.float32)
    for v, c in enumerate(counts):
        total = c.sum()
        if total <= 0: continue
        b = int(np.searchsorted(np.cumsum(c), Q * total))
        out[v] = (float(HISTOGRAM_LOW) + (b + 0.5) / 2.0) * np.log(2.0) + np.log(factor)
    return out
est.reference_from_histogram = ref
