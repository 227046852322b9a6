"""The Python API is the CLI's: every flag of a stage's subcommand is a keyword of its function (and no keyword
lacks a flag), with the same defaults; docs/python.md's table is the generated one; help() documents options
with units; the type stubs parse and name every stage."""
import ast
import inspect
import math
import os
import pathlib
import re
import subprocess
import sys

import pytest

import rivermetry as rm
from rivermetry import _api_table


@pytest.mark.parametrize("function,command", _api_table.STAGES)
def test_every_cli_flag_is_a_keyword_and_back(function, command):
    flags = set()
    for o in rm.cli_flags(command):
        flags.update(o["long"])
    keywords = {r["flag"].lstrip("-") for r in rm.keywords(function) if r["flag"]}
    assert flags, command
    # The CLI's bool options have a --no-x twin; the Python keyword is x=False.
    twins = {f for f in flags if f.startswith("no-") and f[3:] in flags}
    assert flags - twins == keywords, "CLI only: %s; Python only: %s" % (sorted(flags - twins - keywords),
                                                                        sorted(keywords - (flags - twins)))


@pytest.mark.parametrize("function,command", [("simulate", "simulate"), ("run", "run"), ("batch", "batch")])
def test_simulate_and_run_take_the_cli_flags(function, command):
    first = inspect.getdoc(getattr(rm, function)).splitlines()[0]
    params = set(re.findall(r"(\w+):", first[first.index("(") + 1:first.rindex(")")]))
    flags = set()
    for o in rm.cli_flags(command):
        flags.update(n.replace("-", "_") for n in o["long"])
        if o["positional"]:
            flags.add(o["name"])
    assert flags <= params, sorted(flags - params)
    assert params - flags == {"progress"}


@pytest.mark.parametrize("function,command", _api_table.STAGES)
def test_option_defaults_are_the_cli_defaults(function, command):
    """Each option keyword's default is the one its CLI flag shows (both read the same bound instance), and the
    Python value has the option's type."""
    shown = {}
    for o in rm.cli_flags(command):
        for n in o["long"]:
            shown[n] = o["default"]
    checked = 0
    for r in rm.options(command):
        flag = r["flag"].lstrip("-")
        assert flag in shown, flag
        d = r["default"]
        if r["type"] == "bool":
            assert isinstance(d, bool), r
            continue
        assert shown[flag] == r["cli_default"], (flag, shown[flag], r["cli_default"])
        checked += 1
        if r["type"] == "float":
            assert isinstance(d, float) and (math.isnan(d) or repr(d) == r["cli_default"] or float(r["cli_default"]) == d), r
        elif r["type"] == "int":
            assert isinstance(d, int) and str(d) == r["cli_default"], r
        elif r["type"] == "str":
            assert d == r["cli_default"], r
            if "choices" in r:
                assert d in r["choices"], r
    assert checked > 0


def test_the_docs_table_is_the_generated_one(source_dir):
    script = source_dir / "scripts" / "python_api_table.py"
    p = subprocess.run([sys.executable, str(script), "--check"], capture_output=True, text=True,
                       env=dict(os.environ))
    assert p.returncode == 0, p.stderr
    doc = (source_dir / "docs" / "python.md").read_text()
    for function, command in _api_table.STAGES:
        assert "`rivermetry.%s(...)` ↔ `rivermetry %s`" % (function, command) in doc


def test_help_documents_inputs_options_and_units():
    doc = inspect.getdoc(rm.ptv)
    assert doc.startswith("ptv(*, video: str")
    assert "Inputs:" in doc and "Options" in doc
    assert "[--gcp-pixels]" in doc
    assert "m/s" in doc or "px" in doc
    for fn in ("sfm", "water_level", "refraction", "surface", "section", "ptv", "lspiv", "stiv", "discharge",
               "calibrate", "simulate", "run", "batch"):
        assert len(inspect.getdoc(getattr(rm, fn))) > 200, fn
    for name in ("Camera", "Pose", "PointCloud", "TriangleMesh", "Gcps", "Velocities", "ProfileTable",
                 "DischargeReport", "StageResult"):
        assert len(getattr(rm, name).__doc__ or "") > 40, name


def test_type_stubs_parse_and_name_every_stage():
    pkg = pathlib.Path(rm.__file__).parent
    text = (pkg / "_rivermetry.pyi").read_text()
    tree = ast.parse(text)
    functions = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    classes = {n.name for n in tree.body if isinstance(n, ast.ClassDef)}
    for fn in ("sfm", "water_level", "refraction", "surface", "section", "ptv", "lspiv", "stiv", "discharge",
               "calibrate", "simulate", "run", "batch", "options"):
        assert fn in functions, fn
    for c in ("Camera", "Pose", "PointCloud", "StageResult", "InputError", "ProcessingError", "DischargeReport"):
        assert c in classes, c
    ptv = next(n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == "ptv")
    assert [a.arg for a in ptv.args.kwonlyargs][:2] == ["video", "out"]
    assert (pkg / "py.typed").exists()


def test_nan_default_means_unset():
    levels = {r["keyword"]: r for r in rm.options("refraction")}
    assert math.isnan(levels["water_level_m"]["default"])


def test_cmake_install_gives_an_importable_package(tmp):
    import shutil
    build = os.environ.get("RIVERMETRY_BUILD_DIR")
    cmake = shutil.which("cmake")
    if not build or not cmake:
        pytest.skip("RIVERMETRY_BUILD_DIR (set by CTest) or cmake missing")
    p = subprocess.run([cmake, "--install", build, "--prefix", str(tmp / "prefix")], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    site = list((tmp / "prefix").glob("lib/python3*/dist-packages/rivermetry"))
    assert len(site) == 1, list((tmp / "prefix").rglob("*"))[:20]
    assert (site[0] / "_rivermetry.pyi").exists() and (site[0] / "py.typed").exists()
    assert (tmp / "prefix" / "bin" / "rivermetry").exists()
    env = dict(os.environ, PYTHONPATH=str(site[0].parent))
    p = subprocess.run([sys.executable, "-c", "import rivermetry, sys; print(rivermetry.__file__); "
                        "print(len(rivermetry.options('ptv')))"], capture_output=True, text=True, env=env,
                       cwd=str(tmp))
    assert p.returncode == 0, p.stderr
    assert p.stdout.splitlines()[0].startswith(str(site[0])), p.stdout
    assert int(p.stdout.splitlines()[1]) > 50
