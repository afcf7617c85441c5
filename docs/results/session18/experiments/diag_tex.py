import numpy as np, sys
from warptex import bench_quality as bq
from warptex.config import preset
from warptex.optimize import optimize
from warptex.corrupt import CorruptionConfig, corrupt_views
asset = sys.argv[1]
case = bq.quality_case(asset, bq.QUALITY_SIZES["quick"], "cpu")
c = corrupt_views(case.clean_train[..., :3], case.clean_train[..., 3], CorruptionConfig(seed=0, amplitude_px=1.0, amplitude_jitter=0.0, box_count_range=(0, 0)))
cfg = preset("multiphase", maps=("base_color",), log_every=50, **case.corruption.get("overrides", {}))
res = optimize(case.renderer, case.train, c.corrupted, c.masks, cfg, textures=case.true_textures)
a = res.textures.image("base_color", 0); t = case.true_textures.image("base_color", 0); th, tw = t.shape[:2]
uvm = case.renderer.uv_map(case.train); V,H,W = c.corrupted.shape[:3]
mat = uvm.material.numpy().reshape(V,H,W); uv = uvm.uv.numpy().reshape(V,H,W,2)[mat>=0]
x = np.clip((uv[:,0]%1)*tw,0,tw-1).astype(int); y=np.clip((uv[:,1]%1)*th,0,th-1).astype(int)
cnt = np.zeros((th,tw)); np.add.at(cnt,(y,x),1)
err = np.sqrt(((a-t)**2).mean(-1))
from scipy import ndimage
near = ndimage.binary_dilation(cnt>0, iterations=2)
for name, m in (("pixel-seen", cnt>0), ("near seen (2 texels)", near & ~(cnt>0)), ("far", ~near)):
    print(f"{name}: {m.mean():.3f} of texels, rms {np.sqrt((err[m]**2).mean()):.4f}, changed {(err[m]>1e-6).mean():.3f}")
print("texture PSNR", bq._metrics(case, res.textures)["texture_psnr"])
from warptex.seams import island_mask
isl = island_mask(case.renderer.scene, 0, th, tw, margin=0.0)
for name, m in (("island", isl), ("island & far", isl & ~near), ("island & pixel-seen", isl & (cnt>0)), ("outside island", ~isl)):
    print(f"{name}: {m.mean():.3f} of texels, rms {np.sqrt((err[m]**2).mean()):.4f}")
lod = uvm.lod if hasattr(uvm, 'lod') else None
print("lod", None if lod is None else {k: float(np.median(v.numpy().reshape(V,H,W)[mat>=0])) for k, v in (lod or {}).items()})
