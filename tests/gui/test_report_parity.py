"""The CLI and the app give the same seams and the same report for the same mesh, model and settings."""

import json
from pathlib import Path

import numpy as np

from core.cli import main
from core.io import load_mesh
from graphseam_gui import pipeline

ROOT = Path(__file__).resolve().parents[2]
BUNDLED = ROOT / "resources" / "models" / "default"


def without_timings(report: dict) -> dict:
    return {k: v for k, v in report.items() if k != "seconds"}


def test_cli_and_app_write_identical_reports_and_seams(tmp_path):
    assert main(["--quiet", "demo", "--out", str(tmp_path / "demo"), "--count", "1"]) == 0
    mesh_path = sorted((tmp_path / "demo").glob("*.obj"))[0]
    assert main(["--quiet", "unwrap", str(mesh_path), "--model", str(BUNDLED), "--out", str(tmp_path / "cli.obj"),
                 "--report", str(tmp_path / "cli.json")]) == 0
    cli_report = json.loads((tmp_path / "cli.json").read_text())

    # The app's path: its worker jobs, with the controls where the model's tuned settings put them.
    mesh = pipeline.load_mesh(mesh_path)
    model = pipeline.load_model(BUNDLED)
    settings = pipeline.SeamSettings(**(pipeline.model_settings(model) or {}))
    probabilities, _, (found, _) = pipeline.predict_job(None, mesh, model)
    app_report = pipeline.report_job(None, mesh, ("prediction", probabilities), settings, str(tmp_path / "app.json"),
                                     pipeline.initial_labels(mesh), found)
    assert "familiarity" in cli_report
    assert json.loads((tmp_path / "app.json").read_text()) == app_report
    assert without_timings(app_report) == without_timings(cli_report)
    assert "against_labels" in cli_report and cli_report["postprocess"] == settings.postprocess_params().to_dict()

    # Same seams: the app's seams cut the map the CLI exported.
    seams = pipeline.postprocess(mesh, probabilities, settings)
    exported = load_mesh(tmp_path / "cli.obj")
    app_map = pipeline.unwrap(mesh, seams, "final")
    assert np.array_equal(exported.uv_seams, app_map.seams_used)
