"""Shared fixtures: systems are built once per test session (building is the expensive part)."""

import os

import pytest
from hypothesis import HealthCheck, settings

import bistiff as b

os.environ.setdefault("MPLBACKEND", "Agg")
settings.register_profile("ci", max_examples=25, deadline=None, derandomize=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("dev", max_examples=60, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


@pytest.fixture(scope="session")
def bsa():
    return b.BsaSystem(b.paper_chain(), b.paper_bsa())


@pytest.fixture(scope="session")
def vsa():
    return b.VsaSystem(b.paper_chain(), b.paper_vsa())


@pytest.fixture(scope="session")
def sea():
    return b.SeaSystem(b.paper_chain(), b.paper_sea())


@pytest.fixture(scope="session")
def rigid():
    return b.RigidSystem(b.paper_chain())


def reproduce_quick(what: str, tmp_path_factory):
    """Run `bistiff reproduce WHAT --quick` in-process into a fresh folder; return (folder, summary)."""
    import json

    from bistiff.cli import main

    out = tmp_path_factory.mktemp("runs")
    assert main(["reproduce", what, "--quick", "--out", str(out)]) == 0
    return out / what, json.loads((out / what / "summary.json").read_text())
