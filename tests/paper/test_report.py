"""The report is built from the summary files: every paper number beside ours, figures inlined."""

from bistiff.paper.report import write_report
from tests.helpers.runs import reproduce_quick


def test_report_from_quick_runs(tmp_path_factory):
    d1, s1 = reproduce_quick("sim1", tmp_path_factory)
    out = d1.parent
    md, html = write_report(out)
    text = md.read_text()
    assert "2.99" in text and "10.16" in text  # the paper's numbers
    assert f"{s1['bsa']['v_tcp']:.4f}" in text  # ours, read from summary.json
    # the paper's "energy injected" is compared with the positive motor work, and the net work is shown apart
    vsa_row = next(line for line in text.splitlines() if line.startswith("| VSA positive motor work"))
    assert "9.92" in vsa_row and f"{s1['vsa']['positive_work_total']:.2f}" in vsa_row
    assert any(line.startswith("| VSA net motor work") for line in text.splitlines())
    assert "Assumptions" in text and "Deviations" in text
    # like with like: the VSA at the BSA's positive work, its conclusion and figure, read from summary.json
    eq = s1["equal_energy"]["vsa_at_bsa_work"]
    assert "## Equal energy" in text and f"{eq['replay_v_tcp']:.4f}" in text and "fig_energy_speed" in text
    page = html.read_text()
    assert page.startswith("<!DOCTYPE html>") and page.count("data:image/png;base64,") == 6


def test_report_in_a_real_browser(tmp_path_factory):
    """report.html in headless Chromium: no console error, every image (figures and animations) decoded, no
    request beyond the file itself (everything inline: it works offline), and a screenshot that is not blank."""
    import io

    import numpy as np
    from PIL import Image

    from tests.helpers.browser import Browser, chromium

    assert chromium(), "no chromium on PATH: `make test` installs Debian's chromium (apt-get install chromium)"
    d1, _ = reproduce_quick("sim1", tmp_path_factory)
    _, html = write_report(d1.parent)
    page = html.read_text()
    assert page.count("data:image/gif;base64,") == 2  # the BSA and VSA motions of Simulation 1
    with Browser() as b:
        b.load(html)
        images = b.evaluate("Array.from(document.images).map(i => [i.alt, i.complete, i.naturalWidth])")
        assert b.errors() == []
        assert {u for u in b.requests() if not u.startswith("data:")} == {html.resolve().as_uri()}
        shot = np.asarray(Image.open(io.BytesIO(b.screenshot())).convert("L"), float)
    assert len(images) == 8 and all(ok and width > 0 for _, ok, width in images), images
    assert {"bsa_animation", "vsa_animation"} <= {alt for alt, _, _ in images}
    assert shot.std() > 20 and (shot < 128).mean() > 0.005  # text, tables and pictures, not a blank page
