"""The pre-flight report embeds a plot of the run's capture (issue 12), never at its cost."""

from __future__ import annotations

import shutil
from pathlib import Path

from fap_console.preflight import report as reports
from fap_console.preflight.model import Report

SWEEP = Path(__file__).resolve().parents[2] / "docs" / "sweep-capture.jsonl"
PNG = b"\x89PNG\r\n\x1a\n"


def test_the_report_embeds_a_plot_of_its_capture(tmp_path: Path) -> None:
    capture = tmp_path / "capture.jsonl"
    shutil.copy(SWEEP, capture)
    md = reports.write(Report("fapemu://", 0.0, capture=str(capture)), tmp_path, junit=False)
    assert (tmp_path / reports.PLOT).read_bytes().startswith(PNG)
    assert f"]({reports.PLOT})" in md.read_text()


def test_no_capture_no_plot(tmp_path: Path) -> None:
    md = reports.write(Report("fapemu://", 0.0), tmp_path, junit=False)
    assert not (tmp_path / reports.PLOT).exists()
    text = md.read_text()
    assert "## The run, plotted" not in text
    assert "- capture: none, so no plot (the run was not recorded)" in text  # says why


def test_a_capture_that_cannot_be_plotted_still_leaves_the_report(tmp_path: Path) -> None:
    capture = tmp_path / "capture.jsonl"
    capture.write_text("this is not a capture\n")
    md = reports.write(Report("fapemu://", 0.0, capture=str(capture)), tmp_path, junit=False)
    assert "(no plot of the run: " in md.read_text()
    assert (tmp_path / "report.json").exists()
