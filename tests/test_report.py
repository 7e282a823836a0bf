"""The report is built from the summary files: every paper number beside ours, figures inlined."""

from bistiff.experiments.report import write_report
from tests.conftest import reproduce_quick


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
    page = html.read_text()
    assert page.startswith("<!DOCTYPE html>") and page.count("data:image/png;base64,") == 5
