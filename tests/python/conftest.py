"""Shared fixtures of the Python binding tests: a scratch folder per test under the build tree
(RIVERMETRY_TEST_TMP, set by CTest), the CLI binary (RIVERMETRY_BIN) to compare the bindings with, and the small
virtual river (RIVERMETRY_TEST_SURVEY: simulated once by the CTest fixture python.survey; read only)."""
import os
import pathlib
import shutil

import pytest


@pytest.fixture
def tmp(request):
    root = pathlib.Path(os.environ.get("RIVERMETRY_TEST_TMP", "/tmp/rivermetry_pytest"))
    d = root / request.node.name
    shutil.rmtree(d, ignore_errors=True)
    d.mkdir(parents=True)
    return d


@pytest.fixture(scope="session")
def cli():
    exe = os.environ.get("RIVERMETRY_BIN")
    if not exe or not os.path.exists(exe):
        pytest.skip("RIVERMETRY_BIN is not set to the rivermetry binary (CTest sets it)")
    return exe


@pytest.fixture(scope="session")
def source_dir():
    return pathlib.Path(os.environ.get("RIVERMETRY_SOURCE", pathlib.Path(__file__).resolve().parents[2]))


@pytest.fixture(scope="session")
def survey(tmp_path_factory):
    """The small virtual river (seed 1) made by rivermetry.simulate: CTest's shared one, else simulated here."""
    d = os.environ.get("RIVERMETRY_TEST_SURVEY")
    if d and (pathlib.Path(d) / "truth" / "truth.json").exists():
        return pathlib.Path(d)
    import rivermetry as rm
    out = tmp_path_factory.mktemp("survey")
    rm.simulate(out=out, preset="small", seed=1)
    return out
