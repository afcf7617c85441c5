import numpy as np
def auc(score, pos, neg):
    s = np.concatenate([score[pos], score[neg]]); y = np.concatenate([np.ones(pos.sum()), np.zeros(neg.sum())])
    order = np.argsort(s, kind="stable"); r = np.empty(len(s)); r[order] = np.arange(1, len(s)+1)
    return (r[y == 1].sum() - pos.sum()*(pos.sum()+1)/2) / (pos.sum()*neg.sum())
