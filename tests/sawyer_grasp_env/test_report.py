"""``sawyer-grasp report`` on a tiny run: its numbers are those of ``plan`` and ``simulate``, its
HTML and Markdown reference only files that exist, and every table has its rows."""

from __future__ import annotations

import json
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import pytest

from sawyer_grasp_cli import main

TINY = ["--objects", "cube", "--grasps-per-metric", "2", "--trials", "2", "--candidates", "120"]


@pytest.fixture(scope="module")
def report_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("report")
    assert main(["report", "--out", str(out), *TINY]) == 0
    return out


class _Page(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.images: list[str] = []
        self.rows = 0
        self._in_body = False

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        if tag == "img":
            self.images.append(dict(attrs)["src"] or "")
        if tag == "tbody":
            self._in_body = True
        if tag == "tr" and self._in_body:
            self.rows += 1


def test_the_tables_hold_the_numbers_plan_and_simulate_give(
    report_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    plan = tmp_path / "p.json"
    argv = ["plan", "--object", "cube", "--metric", "ferrari_canny", "--top", "2"]
    assert main([*argv, "--candidates", "120", "--out", str(plan)]) == 0
    capsys.readouterr()
    sim = ["simulate", "--plan", str(plan), "--trials", "2", "--pose-noise", "0.005"]
    assert main([*sim, "--yaw-noise", "2", "--json"]) == 0
    simulated = json.loads(capsys.readouterr().out)
    grasps = json.loads(plan.read_text())["grasps"]
    text = (report_dir / "report.md").read_text()
    rows = [line for line in text.splitlines() if line.startswith("| cube | ferrari canny |")]
    assert len(rows) == 2
    for line, g, s in zip(rows, grasps, simulated, strict=True):
        cells = [c.strip() for c in line.strip("|").split("|")]
        assert cells[4] == f"{g['scores']['ferrari_canny']:.4f}"
        assert cells[5] == f"{g['scores']['robust_force_closure']:.2f}"
        assert cells[6].startswith(f"{s['lift_success_rate']:.2f} (")
        assert cells[7].startswith(f"{s['place_success_rate']:.2f} (")


def test_html_and_markdown_reference_existing_files_and_full_tables(report_dir: Path) -> None:
    page = _Page()
    page.feed((report_dir / "report.html").read_text())
    assert len(page.images) >= 2 + 3 + 6  # plots, one picture per metric, a strip per grasp
    for src in page.images:
        assert (report_dir / src).is_file(), src
    assert page.rows == 6  # 3 metrics x 2 grasps
    md = (report_dir / "report.md").read_text()
    for src in [line.split("](")[1].rstrip(")") for line in md.splitlines() if "](" in line]:
        assert (report_dir / src).is_file(), src
    assert "## Summary" in md and sum(line.startswith("| cube |") for line in md.splitlines()) == 6


def test_a_rerun_reuses_the_cache(report_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    before = {p: p.stat().st_mtime_ns for p in (report_dir / "sims").iterdir()}
    assert main(["report", "--out", str(report_dir), *TINY]) == 0
    assert {p: p.stat().st_mtime_ns for p in (report_dir / "sims").iterdir()} == before


def test_bad_grasp_data_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["report", "--out", str(tmp_path), "--grasp-data", "nofile.npz"]) == 2
    assert "expects OBJECT:FILE.npz" in capsys.readouterr().err


def test_the_html_renders_in_a_headless_browser(report_dir: Path, tmp_path: Path) -> None:
    browser = shutil.which("chromium") or shutil.which("chromium-browser")
    if browser is None:
        pytest.skip("no chromium on the PATH (Debian: apt install chromium)")
    png = tmp_path / "page.png"
    subprocess.run(
        [browser, "--headless", "--no-sandbox", "--disable-gpu", f"--screenshot={png}",
         "--window-size=1100,2000", (report_dir / "report.html").as_uri()],
        check=True, capture_output=True, timeout=120,
    )  # fmt: skip
    assert png.stat().st_size > 20_000
