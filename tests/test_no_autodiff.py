"""Black-box discipline: no autodiff anywhere in the package, every Warp module forward-only."""
import importlib
import pathlib
import re

import warp as wp

ROOT = pathlib.Path(__file__).resolve().parents[1]
SOURCES = sorted((ROOT / "warptex").rglob("*.py")) + sorted((ROOT / "kernels").rglob("*.py"))


def test_sources_found():
    assert len(SOURCES) > 10


def test_no_tape_and_no_backward():
    offenders = []
    for path in SOURCES:
        text = path.read_text()
        for pattern in (r"wp\.Tape", r"\bTape\(", r"\.backward\(", r"adjoint\s*=", r"enable_backward\"?\s*[:=]\s*True"):
            if re.search(pattern, text):
                offenders.append(f"{path.relative_to(ROOT)}: {pattern}")
    assert not offenders, offenders


def test_every_kernels_module_disables_backward():
    for path in sorted((ROOT / "kernels").rglob("*.py")):
        if path.name == "__init__.py":
            continue
        text = path.read_text()
        if "@wp.kernel" in text or "@wp.func" in text:
            assert re.search(r'wp\.set_module_options\(\{[^}]*"enable_backward": False', text), path
            for m in re.finditer(r"@wp\.kernel(\([^)]*\))?", text):
                assert m.group(1) and "enable_backward=False" in m.group(1), f"{path}: {m.group(0)}"


def test_loaded_modules_forward_only():
    names = [p.relative_to(ROOT / "kernels").with_suffix("").as_posix().replace("/", ".")
             for p in sorted((ROOT / "kernels").rglob("*.py")) if p.name != "__init__.py"]
    for name in names:
        mod = importlib.import_module(f"warptex.kernels.{name}")
        options = wp.get_module(mod.__name__).options
        assert options.get("enable_backward") is False, name
