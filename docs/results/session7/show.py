import json, sys
for f in sys.argv[1:]:
    d = json.load(open(f))
    for name, v in d['suites'].items():
        print("##", name, round(v['seconds']), "s")
        for r in v['rows']:
            print("  %-45s" % r.get('method'), *(("%.2f" % r[k]) if isinstance(r.get(k), float) else r.get(k) for k in ('train_psnr_masked', 'heldout_psnr_masked', 'train_ssim', 'grid_recovery', 'tint')))
