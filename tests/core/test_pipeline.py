"""core.pipeline: the one composition of the stages (seam sources, progress, cancel, reports)."""

import json

import numpy as np
import pytest

from core import pipeline
from core.errors import GraphSeamError
from core.progress import CancelToken, Cancelled
from core.seams.postprocess import PostprocessParams, postprocess
from core.uv.unwrap import UnwrapOptions
from tests.core.learning_meshes import uv_cube
from tests.core.seams.test_postprocess import noisy_probabilities

PREVIEW = UnwrapOptions(quality="preview")


@pytest.fixture(scope="module")
def cube():
    return uv_cube()


def test_seams_are_cut_as_given(cube):
    result = pipeline.run(cube, seams=cube.uv_seams, options=PREVIEW)
    assert np.array_equal(result.seams, cube.uv_seams)
    assert result.probabilities is None and result.params is None and result.stages == {}
    assert result.unwrap.corner_uvs.shape == (cube.n_faces, 3, 2) and np.isfinite(result.unwrap.corner_uvs).all()
    assert result.report()["shells"] == result.unwrap.report["shells"]


def test_probabilities_give_exactly_the_postprocessed_seams(cube):
    p = noisy_probabilities(cube, cube.uv_seams, seed=3)
    params = PostprocessParams(min_shell_faces=2)
    result = pipeline.run(cube, probabilities=p, params=params, every_stage=True, unwrap_map=False)
    assert np.array_equal(result.seams, postprocess(cube, p, params))
    assert list(result.stages) == ["threshold", "skeleton", "merge", "dst", "ends"]
    assert np.array_equal(result.stages["ends"], result.seams) and result.unwrap is None
    assert set(result.stages) <= set(result.seconds)


def test_live_steps_end_on_the_seams_and_map_of_run(cube):
    p = noisy_probabilities(cube, cube.uv_seams, seed=4)
    steps = list(pipeline.live_steps(cube, probabilities=p, options=PREVIEW))
    kinds = [s[0] for s in steps]
    assert kinds == ["seams", "seams", "unwrap"] and [s[2] for s in steps[:2]] == [False, True]
    once = pipeline.run(cube, probabilities=p, options=PREVIEW)
    assert np.array_equal(steps[1][1], once.seams)
    assert np.allclose(steps[2][1].corner_uvs, once.unwrap.corner_uvs)


@pytest.mark.parametrize("sources", [{}, {"seams": True, "probabilities": True}])
def test_exactly_one_seam_source(cube, sources):
    given = {k: (cube.uv_seams if k == "seams" else cube.uv_seams.astype(float)) for k in sources}
    with pytest.raises(GraphSeamError, match="exactly one seam source"):
        pipeline.run(cube, **given)


def test_progress_reaches_every_stage_and_cancel_stops_between_them(cube):
    p = noisy_probabilities(cube, cube.uv_seams, seed=5)
    events = []
    pipeline.run(cube, probabilities=p, options=PREVIEW, progress=events.append)
    assert {e.stage for e in events} == {"postprocess", "unwrap"}
    assert [e.message for e in events if e.stage == "postprocess"][-1] == "ends"
    token = CancelToken()

    def cancel_after_first(event):
        token.cancel()

    seen = []
    with pytest.raises(Cancelled):
        pipeline.run(cube, probabilities=p, options=PREVIEW, cancel=token,
                     progress=lambda e: (seen.append(e), cancel_after_first(e)))
    assert len(seen) == 1 and seen[0].message == "threshold"


def test_reports_are_valid_json_with_nulls_for_non_finite_numbers(cube, tmp_path):
    result = pipeline.run(cube, seams=cube.uv_seams, options=PREVIEW)
    figures = result.report(labels=cube.uv_seams)
    assert figures["against_labels"]["f1"] == 1.0 and figures["seams"] == int(cube.uv_seams.sum())
    pipeline.write_report(tmp_path / "r.json", {**figures, "nan": float("nan"), "inf": np.float32(np.inf),
                                                "arr": np.array([1.5, np.nan])})
    text = (tmp_path / "r.json").read_text()
    back = json.loads(text, parse_constant=lambda c: pytest.fail(f"non-JSON constant {c}"))
    assert back["nan"] is None and back["inf"] is None and back["arr"] == [1.5, None]


def test_write_outputs_checks_the_export_suffix_before_writing(cube, tmp_path):
    result = pipeline.run(cube, seams=cube.uv_seams, options=PREVIEW)
    with pytest.raises(GraphSeamError, match="cannot export"):
        pipeline.write_outputs(cube, result.unwrap, tmp_path / "a.txt", tmp_path / "r.json")
    assert not any(tmp_path.iterdir())
    pipeline.write_outputs(cube, result.unwrap, tmp_path / "a.obj", tmp_path / "r.json", result.report())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.obj", "r.json"]
