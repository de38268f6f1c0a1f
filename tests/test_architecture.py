"""Architecture guards: core modules stay headless, modalid never imports hexvib, no module
takes a private name of another."""

import ast
import pkgutil
import subprocess
import sys
from pathlib import Path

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
_PROJECT = ("modalid", "hexvib")


def _is_module(dotted: str) -> bool:
    """Whether ``dotted`` names a module or package of the project's source tree."""
    root = Path(modalid.__file__).parent.parent
    path = root.joinpath(*dotted.split("."))
    return path.with_suffix(".py").is_file() or (path / "__init__.py").is_file()


def _private_imports(source: str, module: str) -> list[str]:
    """``from X import _name`` statements of ``source`` (the module ``module``) that take an
    underscore name other than a module object from another module ``X`` of the project."""
    found = []
    package = module.split(".")[:-1]
    for node in ast.walk(ast.parse(source)):
        if not isinstance(node, ast.ImportFrom):
            continue
        if node.level:
            base = package[: len(package) - node.level + 1]
            target = ".".join(base + ([node.module] if node.module else []))
        else:
            target = node.module or ""
        if target == "__future__" or target.split(".")[0] not in _PROJECT:
            continue
        for alias in node.names:
            name = alias.name
            if name.startswith("_") and not name.startswith("__") and not _is_module(
                    f"{target}.{name}"):
                found.append(f"{module}:{node.lineno}: from {target} import {name}")
    return found


def test_private_name_detector_flags_a_crossing_and_allows_module_objects():
    source = ("from __future__ import annotations\n"
              "from modalid.identify import _modal\n"
              "from modalid.io.csv._layout import read_layout\n"
              "from modalid.identify.sdof import ModeEstimate, _receptance\n"
              "from ._common import json_float, _motion_channel\n")
    assert _private_imports(source, "modalid.identify.mdof") == [
        "modalid.identify.mdof:4: from modalid.identify.sdof import _receptance",
        "modalid.identify.mdof:5: from modalid.identify._common import _motion_channel",
    ]


def test_no_private_name_crosses_modules():
    """A helper two modules share is a public name of a private module (``io/uff/_fields.py``);
    importing a private module object (``from modalid.identify import _modal``) is allowed."""
    root = Path(modalid.__file__).parent.parent
    found = []
    files = 0
    for package in _PROJECT:
        for path in sorted((root / package).rglob("*.py")):
            module = ".".join(path.relative_to(root).with_suffix("").parts)
            found += _private_imports(path.read_text(encoding="utf-8"), module)
            files += 1
    assert files > 50
    assert found == []
