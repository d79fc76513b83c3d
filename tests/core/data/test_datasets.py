import json

import pytest

from core.cli import main as cli_main
from core.data.datasets import MH10000Config, build_mh10000, load_split, split_assignment
from core.errors import GraphSeamError
from core.mesh import shell_labels
from tests.conftest import require_data


def test_split_93_3_3_seeded():
    config = MH10000Config()
    a = split_assignment(config)
    counts = {s: sum(1 for v in a.values() if v == s) for s in ("train", "val", "test")}
    assert counts == {"train": 93, "val": 3, "test": 3} and sorted(a) == list(range(99))
    assert a == split_assignment(MH10000Config())
    assert a != split_assignment(MH10000Config(seed=1))
    small = MH10000Config.for_count(3)
    assert (small.val, small.test) == (1, 1)
    with pytest.raises(GraphSeamError, match="no training bodies"):
        split_assignment(MH10000Config(count=6))


def test_build_small_resume_and_parallel_agree(tmp_path):
    data = require_data()
    out = tmp_path / "mh"
    config = MH10000Config.for_count(3, faces=20000, seed=4)
    manifest = build_mh10000(out, data, config, workers=2)
    assert manifest["schema_version"] == 1 and manifest["dataset"] == "MH10000"
    assert {k: len(v) for k, v in manifest["split"].items()} == {"train": 1, "val": 1, "test": 1}
    assert json.loads((out / "manifest.json").read_text())["config"]["faces"] == 20000
    for record in manifest["bodies"]:
        assert 19999 <= record["faces"] <= 20000 and record["shells"] == 9
        assert record["seconds"]["total"] > 0
    meshes = {s: load_split(out, s) for s in ("train", "val", "test")}
    all_meshes = [m for ms in meshes.values() for m in ms]
    assert len(all_meshes) == 3
    for m in all_meshes:
        assert shell_labels(m, m.uv_seams)[0] == 9
    # Each body its own tessellation.
    assert len({m.faces.tobytes() for m in all_meshes}) == 3
    # Resume: remove one body; only it is rebuilt (serially), byte for byte what the parallel run wrote.
    victim = manifest["bodies"][1]
    obj = out / victim["file"]
    before = obj.read_bytes()
    obj.unlink()
    (out / "records" / f"{victim['name']}.json").unlink()
    again = build_mh10000(out, data, config, workers=1)
    assert again["timing"]["bodies_built_this_run"] == 1
    assert obj.read_bytes() == before
    # Other settings in the same folder are refused.
    with pytest.raises(GraphSeamError, match="other settings"):
        build_mh10000(out, data, MH10000Config.for_count(3, faces=15000, seed=4))


def test_cli_dataset_errors(tmp_path, capsys):
    assert cli_main(["--quiet", "dataset", "mh10000", "--out", str(tmp_path), "--count", "2"]) == 2
    assert "--count must be at least 3" in capsys.readouterr().err
    assert cli_main(["--quiet", "dataset", "mh10000", "--out", str(tmp_path / "o"), "--count", "3",
                     "--data", str(tmp_path)]) == 2
    assert "base mesh not found" in capsys.readouterr().err
