"""What the installed package ships: the extension, stubs, py.typed, version, entry points."""
import ast
import os
import re
import sys

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))


def test_installed_files(mm):
    pkg = os.path.dirname(mm.__file__)
    assert os.path.isfile(os.path.join(pkg, "py.typed"))
    assert os.path.isfile(os.path.join(pkg, "_core.pyi"))
    assert os.path.basename(mm._core.__file__).startswith("_core.") and mm._core.__file__.endswith(".so")
    # installed into site-packages, not imported from the source tree
    assert not os.path.abspath(pkg).startswith(os.path.join(ROOT, "bindings"))


def test_version_is_the_cmake_project_version(mm):
    text = open(os.path.join(ROOT, "CMakeLists.txt")).read()
    want = re.search(r"project\(meshmark VERSION ([0-9.]+)", text).group(1)
    assert mm.__version__ == want
    from importlib.metadata import version

    assert version("meshmark") == want


def test_stubs_cover_the_extension(mm):
    """Every public name of _core is declared in _core.pyi (and nothing made up)."""
    pkg = os.path.dirname(mm.__file__)
    tree = ast.parse(open(os.path.join(pkg, "_core.pyi")).read())
    declared = set()
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            declared.add(node.name)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            declared.add(node.target.id)
    public = {n for n in dir(mm._core) if not n.startswith("_")}
    missing = public - declared
    assert not missing, f"not in _core.pyi: {sorted(missing)}"
    optional = {"cli_main", "GltfAsset", "AssetReport"} | {n for n in declared if n.startswith("gltf_")}
    assert {n for n in declared - public if not n.startswith("_")} <= optional
    for cls in ("Record", "Report", "Analysis", "Params", "Document"):
        stub = next(n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == cls)
        names = {m.name for m in stub.body if isinstance(m, ast.FunctionDef)} | {
            m.target.id for m in stub.body if isinstance(m, ast.AnnAssign)
        }
        real = {n for n in dir(getattr(mm._core, cls)) if not n.startswith("_")}
        assert real <= names, (cls, sorted(real - names))


def test_public_api(mm):
    for name in ("embed", "detect", "recover", "info", "psnr", "load", "save", "embed_dir", "Record", "Error"):
        assert name in mm.__all__ and hasattr(mm, name)
    assert mm._core.HAVE_CLI, "the console script needs the CLI linked into the extension"
    assert set(mm.PARAM_NAMES) >= {"sigma", "h", "alpha", "beta", "min_psnr"}


def test_trimesh_is_not_imported(mm):
    """trimesh is optional: importing meshmark must not import it."""
    import subprocess

    code = "import sys, meshmark; print('trimesh' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "False"
