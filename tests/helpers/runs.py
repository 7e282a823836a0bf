"""Runs that several tests read: made once per test module through the CLI, in a fresh folder."""

from tests.helpers.paths import URDF_EXAMPLES


def reproduce_quick(what: str, tmp_path_factory):
    """Run `bistiff reproduce WHAT --quick` in-process into a fresh folder; return (folder, summary)."""
    import json

    from bistiff.cli import main

    out = tmp_path_factory.mktemp("runs")
    assert main(["reproduce", what, "--quick", "--out", str(out)]) == 0
    return out / what, json.loads((out / what / "summary.json").read_text())


def coarse_urdf_run(tmp_path_factory, name: str = "run"):
    """`bistiff run` on the shipped paper-arm URDF experiment on a 10 + 5 grid; (its folder, the TOML text)."""
    from bistiff.cli import main

    out = tmp_path_factory.mktemp(name) / "run"
    text = (URDF_EXAMPLES / "paper_arm.toml").read_text().replace("intervals = [40, 20]", "intervals = [10, 5]")
    text = text.replace('urdf = "paper_arm.urdf"', f'urdf = "{URDF_EXAMPLES / "paper_arm.urdf"}"')
    exp = out.parent / "arm.toml"
    exp.write_text(text)
    assert main(["run", str(exp), "--out", str(out)]) == 0
    return out, text
