import sys, re, ast, collections
rows = collections.defaultdict(dict); labs = []
for f in sys.argv[1:]:
    for line in open(f):
        p = line.split()
        if len(p) < 5 or "{" not in line: continue
        lab, asset = p[0], p[1]; case = p[4]
        d = ast.literal_eval(line[line.index("{", line.index(case)):].split("}")[1] + "}") if False else None
        m = re.search(r"'train_psnr_masked': ([\d.]+), 'heldout_psnr_masked': ([\d.]+)", line)
        if not m: continue
        rows[(asset, case)][lab] = float(m.group(1))
        if lab not in labs: labs.append(lab)
print("asset case " + " ".join(labs))
for (a, c), d in sorted(rows.items()):
    print(f"{a[:8]:8s} {c:9s} " + " ".join(f"{d.get(l, float('nan')):7.2f}" for l in labs))
