"""`warptex demo` (the README's first command) runs end to end; a few steps keep it short."""
import json

from warptex.cli import main


def test_demo_smoke(tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out), "--device", "cpu", "--steps", "3", "--quiet"]) == 0
    printed = capsys.readouterr().out
    assert "| plain |" in printed and "| multiphase |" in printed
    html = (out / "report.html").read_text()
    assert "Convergence" in html and "Views" in html
    for name in ("optimized.glb", "history.json", "convergence.png", "grids.npz"):
        assert (out / name).exists(), name
    assert len(list((out / "targets").glob("*.png"))) == 12
    assert json.loads((out / "history.json").read_text())["step"][-1] == 2
