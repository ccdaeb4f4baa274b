"""The import layers of docs/architecture.md hold (import-linter, imports inside functions
included), and the modules the layers moved keep their public names."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_import_layers_are_kept():
    beside = Path(sys.executable).parent / "lint-imports"  # where pip put it, PATH or not
    exe = str(beside) if beside.exists() else shutil.which("lint-imports")
    if exe is None:
        pytest.fail("lint-imports is not installed (pip install -e '.[test]')")
    r = subprocess.run([exe], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "Contracts: 1 kept, 0 broken." in r.stdout


def test_moved_names_warn_and_still_work():
    code = (
        "import warnings\n"
        "warnings.simplefilter('error')\n"
        "import invphys\n"
        "try:\n"
        "    invphys.io.load_run\n"
        "except DeprecationWarning as e:\n"
        "    print('warned:', e)\n"
        "warnings.simplefilter('ignore')\n"
        "assert invphys.io.load_run is invphys.build.load_run is invphys.load_run\n"
        "assert invphys.fit.write_maps is invphys.io.write_maps\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "warned: invphys.io.load_run moved to invphys.build.load_run" in r.stdout


# What counts as reading, writing or printing in the inference layer: calls, methods and
# modules. Found by parsing the code (docstrings and comments do not count).
_IO_CALLS = {"print", "open", "input", "breakpoint"}
_IO_METHODS = {
    "write", "write_text", "write_bytes", "read_text", "read_bytes", "to_netcdf", "to_csv",
    "to_parquet", "to_json", "savefig", "mkdir", "unlink", "rename", "rmdir", "touch",
    "makedirs", "remove", "save", "savez", "savetxt", "dump", "open_dataset", "read_csv",
}  # fmt: skip
_IO_MODULES = {"tqdm", "rich", "h5py", "netCDF4", "imageio", "shutil", "tempfile"}


def _io_uses(path: Path) -> list[str]:
    import ast

    found = []
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        where = f"{path.relative_to(ROOT)}:{getattr(node, 'lineno', '?')}"
        if isinstance(node, ast.Call):
            f = node.func
            if isinstance(f, ast.Name) and f.id in _IO_CALLS:
                found.append(f"{where} calls {f.id}()")
            elif isinstance(f, ast.Attribute) and f.attr in _IO_METHODS:
                found.append(f"{where} calls .{f.attr}()")
        elif (
            isinstance(node, ast.Attribute)
            and node.attr in {"stdout", "stderr"}
            and isinstance(node.value, ast.Name)
            and node.value.id == "sys"
        ):
            found.append(f"{where} uses sys.{node.attr}")
        elif isinstance(node, ast.Import | ast.ImportFrom):
            names = (
                [a.name for a in node.names]
                if isinstance(node, ast.Import)
                else [node.module or ""]
            )
            for n in names:
                if n.split(".")[0] in _IO_MODULES:
                    found.append(f"{where} imports {n}")
    return found


def test_the_inference_layer_reads_writes_and_prints_nothing():
    """invphys.fit computes; files, terminals and progress bars belong to the callers."""
    files = sorted((ROOT / "src" / "invphys" / "fit").glob("*.py"))
    assert len(files) > 10
    found = [u for f in files for u in _io_uses(f)]
    assert not found, "\n".join(found)


def test_the_purity_check_finds_what_it_looks_for(tmp_path):
    bad = ROOT / "src" / "invphys" / "io" / "_chain.py"  # the chain file: h5py, writes
    assert any("imports h5py" in u for u in _io_uses(bad))
    assert any("imports tqdm" in u for u in _io_uses(ROOT / "src/invphys/report/_progress.py"))
