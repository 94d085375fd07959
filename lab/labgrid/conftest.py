"""pytest options of the rig's labgrid example (see README.md).

--rig PATH            the rig executable (default: $RIG, else `rig` on PATH, else build/bin/rig)
--rig-scenario PATH   the scenario to run on the place (default: scenarios/paper.toml)
--rig-db PATH         the results database (default: a fresh one in the test's tmp_path)
"""
import os
import pathlib
import shutil

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]


def pytest_addoption(parser):
    group = parser.getgroup("rig")
    group.addoption("--rig", default=os.environ.get("RIG") or shutil.which("rig") or str(REPO / "build/bin/rig"),
                    help="the rig executable")
    group.addoption("--rig-scenario", default=str(REPO / "scenarios/paper.toml"), help="scenario file to run")
    group.addoption("--rig-db", default=None, help="results database (default: one per test in tmp_path)")


@pytest.fixture
def rig_options(request, tmp_path):
    opts = request.config.option
    return {
        "rig": opts.rig,
        "scenario": opts.rig_scenario,
        "db": opts.rig_db or str(tmp_path / "rig-results.sqlite"),
    }
