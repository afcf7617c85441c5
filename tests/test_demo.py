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
    # plain and multiphase side by side, with the clean reference the synthetic case knows
    assert '<div class="label">plain</div>' in html and '<div class="label">multiphase</div>' in html
    for image in ("views/reference_000.png", "views/after_plain_000.png", "views/after_000.png",
                  "views/diff_000.png", "views/refdiff_000.png", "uncertainty/uncertainty_000.png"):
        assert f'src="{image}"' in html and (out / image).is_file(), image
    assert "uncertainty/uncertainty_plain_000.png" not in html  # plain learns none: a placeholder says so
    assert "plain learns no uncertainty maps" in html
    assert "<dt>Device</dt>" in html and "steps/s" in html
    for name in ("optimized.glb", "history.json", "convergence.png", "grids.npz"):
        assert (out / name).exists(), name
    assert len(list((out / "targets").glob("*.png"))) == 12
    assert json.loads((out / "history.json").read_text())["step"][-1] == 2


def test_demo_refuses_a_folder_of_other_files(tmp_path, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "report.html").write_text("my own page")
    assert main(["demo", "--out", str(out), "--device", "cpu", "--steps", "1", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("warptex: error: ") and str(out) in err and len(err.strip().splitlines()) == 1
    assert (out / "report.html").read_text() == "my own page" and sorted(p.name for p in out.iterdir()) == ["report.html"]


def test_demo_folder_rule(tmp_path):
    """The demo's OUT: an earlier demo is replaced; a user's file, or another command's run, is refused."""
    import pytest

    from warptex.errors import WarptexError
    from warptex.run_folder import DEMO_OUTPUTS, RunFolder

    def previous_run(out, command):
        folder = RunFolder(str(out), DEMO_OUTPUTS, replace_previous=True).check()
        (folder.stage() / "report.html").write_text(f"{command} page")
        folder.commit({"command": command})

    demo, other = tmp_path / "demo", tmp_path / "other"
    previous_run(demo, "demo")
    previous_run(other, "optimize")
    RunFolder(str(demo), DEMO_OUTPUTS, replace_previous=True, only_replaces="demo").check()
    with pytest.raises(WarptexError, match="not an earlier demo"):
        RunFolder(str(other), DEMO_OUTPUTS, replace_previous=True, only_replaces="demo").check()
    (demo / "notes.txt").write_text("mine")  # no output lands on it, but the folder is no longer the demo's
    with pytest.raises(WarptexError, match="notes.txt was not written by warptex"):
        RunFolder(str(demo), DEMO_OUTPUTS, replace_previous=True, only_replaces="demo").check()
