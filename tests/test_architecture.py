"""Architecture guards: core modules stay headless, modalid never imports hexvib."""

import pkgutil
import subprocess
import sys

import hexvib
import modalid

_FRONT = ("plot", "report", "cli")


def _core_modules(package) -> list[str]:
    names = []
    for info in pkgutil.walk_packages(package.__path__, prefix=package.__name__ + "."):
        if not any(part.startswith(_FRONT) or part.startswith("_cli") for part in
                   info.name.split(".")[1:]):
            names.append(info.name)
    return names


def _run(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=False)


def test_core_modules_do_not_import_matplotlib():
    modules = _core_modules(modalid) + _core_modules(hexvib)
    assert "modalid.frf" in modules
    code = (
        "import importlib, sys\n"
        f"for name in {modules!r}:\n"
        "    importlib.import_module(name)\n"
        "bad = [m for m in sys.modules if m.startswith('matplotlib')]\n"
        "print(len(bad))\n"
    )
    result = _run(code)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "0"


def test_modalid_never_imports_hexvib():
    modules = [m for m in _core_modules(modalid)]
    modules += [info.name for info in pkgutil.walk_packages(modalid.__path__, "modalid.")]
    code = (
        "import importlib, sys\n"
        f"for name in {sorted(set(modules))!r}:\n"
        "    importlib.import_module(name)\n"
        "print(any(m == 'hexvib' or m.startswith('hexvib.') for m in sys.modules))\n"
    )
    result = _run(code)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "False"


def test_the_command_lines_start_without_the_heavy_modules_they_may_not_need():
    # every command pays for what `import hexvib.cli` / `modalid.cli` pulls in: the
    # identification, time integration, optimisation and plotting are imported where used
    heavy = ("scipy.integrate", "scipy.optimize", "scipy.signal", "modalid.identify",
             "modalid.campaign", "matplotlib", "pandas")
    code = (
        "import sys\n"
        "import hexvib.cli, modalid.cli\n"
        f"print(sorted(m for m in {heavy!r} if m in sys.modules))\n"
    )
    result = _run(code)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "[]"
