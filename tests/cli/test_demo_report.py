"""`sysid demo` and `sysid report` from the command line (cli/report_cmds.py, sysid/report/).

The default test runs ``sysid demo --quick`` once (~30 s on two cores: 2-period excitations, 5
optimiser iterations, short scenarios) and checks the folder, the progress lines, the report's figures and the report
command on part of the same folder, with its PDF (drawing the demo's 23 figures into a PDF as well would
double the demo's ~25 s of figures; ``--pdf`` reaching the demo is checked without running it). The
full-length demo (with ``--pdf``) and the headless-Chromium rendering are ``-m slow``.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import time
from html.parser import HTMLParser
from pathlib import Path

import pytest

from sysid.pipeline.demo import MANIFEST
from sysid.report import FIGURE_IDS

from tests.helpers import assert_one_line_error, run_cli, run_main
from tests.params_digest import params_digest

ROOT = Path(__file__).resolve().parents[2]
MCAPS = ["train", "validation", "observer_test", "replay", "scenario_alpha_on", "scenario_alpha_off",
         "scenario_handshake_variable", "scenario_handshake_fixed", "scenario_hug_0.5", "scenario_hug_0.3"]


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    folder = tmp_path_factory.mktemp("demo") / "run"
    started = time.perf_counter()
    result = run_cli("demo", "-o", str(folder), "--quick", "--json", timeout=600)
    assert result.returncode == 0, result.stderr
    return folder, json.loads(result.stdout), result.stderr, time.perf_counter() - started


class _Figures(HTMLParser):
    """Collects figure ids, whether each has an image and a caption, and every external reference."""

    def __init__(self) -> None:
        super().__init__()
        self.figures: dict[str, dict[str, bool]] = {}
        self.current: str | None = None
        self.external: list[str] = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        for key in ("src", "href"):
            if a.get(key) and not a[key].startswith(("data:", "#")):
                self.external.append(a[key])
        if tag == "figure":
            self.current = a.get("id", "")
            self.figures[self.current] = {"img": False, "caption": False}
        elif tag == "img" and self.current is not None:
            self.figures[self.current]["img"] = a.get("src", "").startswith("data:image/png;base64,")
        elif tag == "figcaption" and self.current is not None:
            self.figures[self.current]["caption"] = True

    def handle_endtag(self, tag):
        if tag == "figure":
            self.current = None


def test_demo_writes_every_output(demo):
    folder, summary, stderr, _ = demo
    for name in ["report.html", "params.json", "params.yaml", "ever6_identified.urdf", MANIFEST,
                 "traj_paper.csv", "traj_optimized.json", *[f"{m}.mcap" for m in MCAPS]]:
        assert (folder / name).is_file(), name
    for stem in MCAPS[4:]:
        assert (folder / f"{stem}.admittance.csv").is_file()
    assert summary["files"]["report"] == str(folder / "report.html")
    assert summary["files"]["urdf"].endswith("ever6_identified.urdf")
    f = summary["figures"]
    assert f["condition_number_optimized"] < f["condition_number_paper"] / 10
    # current noise alone gives 0.064-0.092 N·m per joint; the quick fit stays within 30 % of it
    assert 0.05 < f["rmse_validation"] < 0.12 and f["replay_tracking_rmse"] < 0.2
    assert not list(folder.parent.glob(".run.previous-*")) and not list(folder.glob(".*.tmp"))
    manifest = json.loads((folder / MANIFEST).read_text())
    assert manifest["schema"] == "sysid.demo/1" and len(manifest["stages"]) == 15


# The digest of the quick demo's params.json (every number, option and warning; not the creation time,
# paths or log hashes). Pinned before the issue-15 refactor: a change that is meant to keep the
# numerics must keep it; a change that is meant to alter them updates it here and says why in its
# commit. Measured on this project's CI machine (x86-64, numpy's OpenBLAS): another BLAS may round
# differently, so the pin is skipped off CI unless SYSID_PIN_DIGEST=1.
# History: 9f64c8e4… before the refactor (kept through the identified model, friction table,
# scenario registry and layers merges); be7ea894… the new excitation optimiser (κ 4.456 for
# 14.68); ae60be2d… numpy filters, the active-set CV QPs and the lifted LMI, each the same
# computation to rounding (on the pre-refactor demo the filters alone moved every parameter by
# at most 7e-12 of its std, same choices and warnings; the active set moved the Panda bench's
# CV scores by at most 6e-11 relative, the lifted LMI its training RMSE by 1.3e-9 relative);
# ec9cd96a… the active set's solves in numpy instead of scipy.linalg's cho_solve (issue 16: the CSV fit
# imports no scipy): the 56 CV scores moved by at most 4.6e-13 relative, nothing else (same choice,
# parameters, warnings; with scipy's solves the numpy pivoted QR and lazy imports give ae60be2d… exactly);
# 4c3b2486… the CV QPs share their set-up per fold (scales, projector), eliminate the unbounded
# variables before the active set and try the previous weight's active bounds: against ae60be2d… only
# the 56 CV scores moved, by at most 2.9e-13 relative (same choice, parameters, warnings);
# e951a7b3… the CV blocks cut from the fit's own windows (the fit sums them), the LMI step by the
# numpy barrier method (ipopt the fallback) and the CV priors along one eigen-decomposition per
# fold: against 4c3b2486… the parameters moved by at most 1.7e-10 of their std, the CV scores by
# 3.8e-13 relative, the RMSEs by 3.9e-13 (same choice, warnings); 0b65e94b… the barrier's t grown 100x
# per centring and the CV residuals of all weights in one product: against 4c3b2486… the parameters
# moved by at most 1.8e-9 of their std, the CV scores by 4.2e-13, the RMSEs by 1.2e-12 (same choice, warnings);
# cc97ce71… schema sysid.params/2 with its drives block and fit.noise_floor_estimate_Nm: without those
# three keys the file hashes to 0b65e94b… exactly (every number and warning the same).
# a8a5d44c… the fit of the chosen options is the explicit fit of them (its own cut-off's trim, 32 samples
# each end, not the longest candidate's 145: 1138 samples fitted instead of 912; same choice, 40 Hz and
# prior 1e-3; training RMSE 0.08678 against 0.08744 N·m, validation 0.08390 against 0.08386 N·m) and
# fit.selection says which samples scored the candidates (scored_samples, segments, tie_tolerance).
# a8393d37… a record's edges trimmed to a 1e-6 filter residual (was 1e-3), the CV segments' margins the
# same, with the motors (drives) and the noise floor estimate in params.json: 40 Hz as before, prior 0.01
# (was 1e-3), 1078 samples fitted, training RMSE 0.08737 N·m, validation 0.08383 N·m (landed: 0.08386).
# 984a079c… fit.identifiability (the check before the solve: 27 of 46 base parameters informed at the
# chosen prior 0.01, 3 prior-decided directions): without that key the file hashes to a8393d37… exactly.
# 590761b9… a record's edges trimmed at a 1e-3 residual again (the 1e-6 trim cost the short real Kinova
# logs 4 points of held-out error), with the odd extension at a record's own edges lasting the filter's
# decay to 1e-3 (sysid.signals.iir.PAD_RESIDUAL); fit.delay and fit.identifiability present: 40 Hz, prior
# 1e-3, 1138 samples, training RMSE 0.08678 N·m, validation 0.08390 N·m (as a8a5d44c… to 4 digits).
# b2aadfad… --delay auto the default: the search scores ±10 ms, stops (its parabola promises 1e-7) and keeps
# no delay, recorded in fit.delay (and fit.selection.delay); with that record replaced by the --delay off
# one the file hashes to 590761b9… exactly (every parameter, score and warning the same).
# a698bf37… the QP answered by the numpy active set (fit.solver: active-set, "KKT point", residual 4.4e-16,
# where qpOASES said "Successful return.") and the delay search's first step 2 ms at any rate (±2 ms, then
# two refinements, 0.294 ms best at 0.12 %, within the tie tolerance: none kept): 40 Hz, prior 1e-3, 1138
# samples, validation 0.083898 N·m, as 590761b9… to the digits printed.
# 7e817aca… the fit's null-space projector from the closed-form basis of the unidentifiable directions
# (a QR of p × (p − r) instead of the identifiable p × r, the same projector to 4e-15): against a698bf37…
# the parameters moved by at most 4.2e-13 of their std, the CV scores by 2.5e-13 relative, the RMSEs by
# 2.5e-13 (same choice, 40 Hz and prior 1e-3, no delay kept, same warnings).
DEMO_PARAMS_DIGEST = "7e817aca4b9d83b1d1c29cdd8b63ce60aafc914813664701193b90b0557374bc"


@pytest.mark.skipif(not (os.environ.get("CI") or os.environ.get("SYSID_PIN_DIGEST")),
                    reason="digest pinned for the CI machine's BLAS")
def test_demo_params_are_bit_identical_to_the_pinned_run(demo):
    folder, _, _, _ = demo
    assert params_digest(folder / "params.json") == DEMO_PARAMS_DIGEST


def test_progress_is_one_line_per_stage_without_carriage_returns(demo):
    _, summary, stderr, _ = demo
    assert "\r" not in stderr
    stages = [line for line in stderr.splitlines() if line.startswith("sysid demo [")]
    assert len(stages) == len(summary["stages"]) == 15
    assert all(re.search(r": \d+\.\d s", line) for line in stages)


def test_report_holds_every_figure_self_contained(demo):
    folder, _, _, _ = demo
    text = (folder / "report.html").read_text(encoding="utf-8")
    parser = _Figures()
    parser.feed(text)
    missing = [fid for fid in FIGURE_IDS if fid not in parser.figures]
    assert not missing
    assert all(v["img"] and v["caption"] for v in parser.figures.values()), parser.figures
    assert parser.external == [] and "<script" not in text  # reads offline
    for caption in ("Fig. 2", "Fig. 9", "Fig. 11", "Fig. 12", "Fig. 14", "Fig. 15", "Fig. 16", "Fig. 18",
                    "Fig. 19", "Fig. 20"):
        assert caption in text, caption
    for table in ("Physical consistency per link", "Standard parameters", "Base parameters", "Inputs of the fit",
                  "Stage wall times", "Tick-to-tick roughness check"):
        assert table in text, table


def test_the_warnings_box_lists_every_flag_of_the_tables(demo):
    """Issue 14: 'Warnings: none' in green beside a table flagging 4 parameters off by > 3σ."""
    folder, _, _, _ = demo
    text = (folder / "report.html").read_text()
    warnings_box = text[text.index("<h3>Warnings</h3>"):]
    warnings_box = warnings_box[:warnings_box.index("</ul>") if "</ul>" in warnings_box else 200]
    for flag, wording in (("error &gt; 3σ", "more than 3σ"), ("poorly identified", "poorly identified"),
                          ("at upper bound", "at a bound"), ("at lower bound", "at a bound")):
        if f"<td>{flag}" in text or f", {flag}" in text:
            assert wording in warnings_box, (flag, warnings_box[:300])
    assert "<p class='ok'>none</p>" not in warnings_box or "class='flag'" not in text
    # printable: the parameter tables' scroll boxes open up on paper
    assert "@media print{" in text and ".scroll{max-height:none" in text


def test_table_warnings_name_each_kind_of_flag():
    from sysid.report.analysis import BaseRow
    from sysid.report.sections_fit import table_warnings

    rows = [BaseRow("b1", "m1", 1.0, 0.1, 10.0, 1.537), BaseRow("b2", "m2", 1.0, 2.0, 200.0, 1.0),
            BaseRow("b3", "m3", 1.0, 0.1, 10.0, 1.05)]
    lines = table_warnings([], rows, ["link3"])
    assert any("1 base parameter(s) more than 3σ" in w and "5.37σ at b1" in w for w in lines)
    assert any("poorly identified" in w and "b2" in w for w in lines)
    assert any("link3" in w and "--consistency lmi" in w for w in lines)
    assert table_warnings([], [rows[2]], []) == []


def test_report_command_reports_the_figures_a_partial_folder_holds(demo, tmp_path):
    """`sysid report --pdf` on a folder holding only the demo's optimized excitation: its figures in the
    HTML and the PDF, every other figure named as missing with a warning saying why, exit 0. The same
    command on the whole
    demo folder (23 figures, ~20 s of drawing, which the demo's own report already draws through the
    same ``write_report``: ``test_report_holds_every_figure_self_contained``) is ``-m slow`` below."""
    folder, _, _, _ = demo
    partial = tmp_path / "partial"
    partial.mkdir()
    names = ["traj_optimized.csv", "traj_optimized.json"]
    for name in names:
        shutil.copy(folder / name, partial / name)
    out = tmp_path / "again.html"
    result = run_cli("report", str(partial), "-o", str(out), "--pdf", "--json")
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    drawn, missing = summary["figures"], summary["missing_figures"]
    assert "fig-excitation" in drawn and "fig-parameters" in missing and "fig-hug-compare" in missing
    assert set(FIGURE_IDS) <= set(drawn) | set(missing) and not set(drawn) & set(missing)
    assert summary["n_figures"] == len(drawn)
    assert any("no params.json" in w for w in summary["warnings"]) and "no params.json" in result.stderr
    assert out.is_file() and summary["pdf"] == str(out.with_suffix(".pdf"))
    assert out.with_suffix(".pdf").read_bytes()[:5] == b"%PDF-"
    assert sorted(p.name for p in partial.iterdir()) == names  # nothing written into the folder read


def test_demo_pdf_flag_reaches_the_demo(tmp_path, monkeypatch):
    """``sysid demo --pdf`` asks the demo for report.pdf (the demo writes it with the report's own
    ``write_report``, checked above; the whole demo with --pdf: ``-m slow``)."""
    import sysid.pipeline.demo as demo_module
    from sysid.errors import InputError

    asked = []

    def record(spec, progress=None):
        asked.append(spec)
        raise InputError("stopped by the test")

    monkeypatch.setattr(demo_module, "run_demo", record)
    for flags, pdf in (([], False), (["--pdf"], True)):
        assert_one_line_error(run_main("demo", "-o", str(tmp_path / "run"), "--quick", *flags), "stopped by the test")
        assert asked[-1].pdf is pdf and asked[-1].quick and asked[-1].output == tmp_path / "run"


@pytest.mark.slow  # the default suite: the partial-folder test above and the demo's own report
def test_report_command_rebuilds_the_report_of_the_folder(demo, tmp_path):
    folder, _, _, _ = demo
    out = tmp_path / "again.html"
    result = run_cli("report", str(folder), "-o", str(out), "--json")
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    assert summary["missing_figures"] == [] and summary["n_figures"] >= len(FIGURE_IDS)
    assert out.is_file() and summary["pdf"] is None


def test_report_errors_are_one_line_and_write_nothing(demo, tmp_path):
    folder, _, _, _ = demo
    html = str(tmp_path / "r.html")
    assert_one_line_error(run_main("report", str(tmp_path / "nope"), "-o", html), "no such folder")
    assert_one_line_error(run_main("report", str(folder), "-o", str(tmp_path / "r.txt")), "expected a .html")
    assert_one_line_error(run_main("report", str(tmp_path), "-o", html), "holds no sysid output")
    assert list(tmp_path.iterdir()) == []


def test_demo_refuses_a_folder_it_did_not_write(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    assert_one_line_error(run_main("demo", "-o", str(tmp_path), "--quick"), "not a sysid demo")
    assert_one_line_error(run_main("demo", "-o", str(tmp_path / "notes.txt"), "--quick"), "not a folder")
    assert_one_line_error(run_main("demo", "-o", str(tmp_path / "a" / "b"), "--quick"), "does not exist")
    assert_one_line_error(run_main("demo", "-o", str(tmp_path / "x"), "--time-limit", "0"), "--time-limit")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]


def test_a_failed_demo_removes_its_folder_and_restores_the_previous_one(tmp_path, monkeypatch):
    import sysid.excitation
    from sysid.errors import SolverError
    from sysid.pipeline.demo import DemoSpec, run_demo

    previous = tmp_path / "run"
    previous.mkdir()
    (previous / MANIFEST).write_text("{}")
    (previous / "report.html").write_text("old")

    def broken(*args, **kwargs):
        raise SolverError("optimiser failed")

    monkeypatch.setattr(sysid.excitation, "excite", broken)
    with pytest.raises(SolverError):
        run_demo(DemoSpec(output=previous, quick=True))
    assert (previous / "report.html").read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]
    fresh = tmp_path / "fresh"
    with pytest.raises(SolverError):
        run_demo(DemoSpec(output=fresh, quick=True))
    assert not fresh.exists()


@pytest.mark.slow  # the default suite: the report command's --pdf and the flag reaching the demo, above
def test_quick_demo_with_pdf_writes_the_report_pdf(tmp_path):
    folder = tmp_path / "run"
    result = run_cli("demo", "-o", str(folder), "--quick", "--pdf", "--json", timeout=900)
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    assert summary["files"]["pdf"] == str(folder / "report.pdf")
    assert (folder / "report.pdf").read_bytes()[:5] == b"%PDF-"
    assert re.search(r"^sysid demo \[15/15\] report.html and report.pdf: ", result.stderr, re.M)


@pytest.mark.slow
def test_full_demo_runs_in_under_three_minutes(tmp_path):
    started = time.perf_counter()
    result = run_cli("demo", "-o", str(tmp_path / "full"), "--json", timeout=900)
    wall = time.perf_counter() - started
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    print(f"\nsysid demo: {wall:.1f} s wall ({summary['wall_time_s']:.1f} s in the pipeline)")
    assert wall < 180.0  # the budget on a 2-core machine
    assert summary["figures"]["rmse_validation"] < 1.1 * 0.0922  # within 10 % of the worst joint's noise floor


@pytest.mark.slow
def test_two_demos_give_the_same_params_json(tmp_path):
    """Issue 14: the optimiser stopped on wall-clock time, so two demos differed (κ 3.889 vs 3.951).
    It now stops on iterations; the wall-time limit is only a safety cut (and says so)."""
    runs = []
    for _ in range(2):  # the same folder both times (params.json records its input paths)
        result = run_cli("demo", "-o", str(tmp_path / "run"), "--quick", "--json", timeout=900)
        assert result.returncode == 0, result.stderr
        assert "time limit" not in result.stderr  # a cut by the clock would make the runs differ
        runs.append({name: (tmp_path / "run" / name).read_bytes() for name in ("params.json", "traj_optimized.csv")})
    first, second = (json.loads(r["params.json"]) for r in runs)
    differ = sorted(k for k in set(first) | set(second) if first.get(k) != second.get(k))
    assert runs[0]["traj_optimized.csv"] == runs[1]["traj_optimized.csv"]
    # every number, option and warning the same; only the creation time and the hashes of the
    # MCAP logs (which carry their own write times) may differ: tests/params_digest.py drops those
    assert set(differ) <= {"created", "fit"}, differ
    digests = []
    for k, r in enumerate(runs):
        path = tmp_path / f"params{k}.json"
        path.write_bytes(r["params.json"])
        digests.append(params_digest(path))
    assert digests[0] == digests[1], differ


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("chromium") is None and shutil.which("chromium-browser") is None,
                    reason="chromium not installed (apt-get install -y chromium)")
def test_report_renders_in_headless_chromium(demo, tmp_path):
    folder, _, _, _ = demo
    script = ROOT / "tests" / "report" / "render_report.sh"
    done = subprocess.run(["bash", str(script), str(folder / "report.html"), str(tmp_path), "3000"],
                          capture_output=True, text=True, timeout=300, env={**os.environ})
    assert done.returncode == 0, done.stderr
    Image = pytest.importorskip("PIL.Image")

    shot = Image.open(tmp_path / "report_full.png")
    assert shot.size[0] == 1400
    import numpy as np

    pixels = np.asarray(shot.convert("L").resize((70, 1500)))
    assert np.unique(pixels).size > 50  # something was drawn, not a blank page
