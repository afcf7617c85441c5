"""The two experimental hooks of session 24, applied to a frozen copy of warptex/optimize.py
(not to the repository): python hooks.py SITE/warptex/optimize.py
WT_WARM=f  multiplies the texture rate by min(1, (step + 1) / (f * steps)) (a linear warm-up);
WT_AVG=f   returns the mean of the maps over the last f of the steps (Polyak-Ruppert averaging);
WT_RESTART=f (WT_PEAK=p)  a second cosine cycle from p x texture_lr at f of the steps;
WT_SLOW=f (WT_SLOW_SCALE=c)  the texture rate held at c x texture_lr for the first f of the steps."""
import sys

p = sys.argv[1]
s = open(p).read()
edits = [
    ("""                lr_scale = config.lr_decay + (1 - config.lr_decay) * 0.5 * (1 + math.cos(math.pi * frac))
""", """                _w = float(os.environ.get("WT_WARM", "0"))
                if _w > 0:
                    lr_scale *= min(1.0, (step + 1) / (_w * config.steps))
"""),
    ("""                lr_scale = config.lr_decay + (1 - config.lr_decay) * 0.5 * (1 + math.cos(math.pi * frac))
""", """                _rf = float(os.environ.get("WT_RESTART", "0"))
                if _rf > 0:
                    _cut = _rf * config.steps
                    _peak = float(os.environ.get("WT_PEAK", "0.3"))
                    if step < _cut:
                        _f, _top = step / _cut, 1.0
                    else:
                        _f, _top = (step - _cut) / max(config.steps - 1 - _cut, 1), _peak
                    lr_scale = config.lr_decay + (_top - config.lr_decay) * 0.5 * (1 + math.cos(math.pi * _f))
                _sf = float(os.environ.get("WT_SLOW", "0"))
                if _sf > 0 and step < _sf * config.steps:
                    lr_scale = float(os.environ.get("WT_SLOW_SCALE", "0.05"))
"""),
    ("""                steps_done = step + 1
""", """                _af = float(os.environ.get("WT_AVG", "0"))
                if _af > 0 and step >= (1 - _af) * config.steps:
                    _n = _avg.setdefault("n", 0)
                    for _k in names:
                        _x = params[_k].numpy().astype(np.float64)
                        _avg[_k] = _x if _n == 0 else _avg[_k] + (_x - _avg[_k]) / (_n + 1)
                    _avg["n"] = _n + 1
"""),
    ("""    out = start.copy()
    for n in names:
        out.data[n] = params[n].numpy().copy()
""", """    if _avg.get("n", 0) > 0:
        for n in names:
            out.data[n] = _avg[n].astype(np.float32)
"""),
]
for anchor, added in edits:
    assert anchor in s, anchor
    s = s.replace(anchor, anchor + added)
s = s.replace('    history = {"step": [],', '    _avg = {}\n    history = {"step": [],', 1)
s = s.replace("\nimport math\n", "\nimport os\nimport math\n", 1)
open(p, "w").write(s)
