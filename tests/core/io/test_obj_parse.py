"""The vectorized OBJ parser gives exactly what the line-by-line one gives, or hands the file over to it."""

from pathlib import Path

import numpy as np
import pytest

from core.errors import MeshError
from core.io.obj_fast import NotFast, parse_fast
from core.io.obj_text import parse_lines, prepare_text

FIELDS = ("positions", "texcoords", "corner_v", "corner_t", "poly_start", "poly_group")


def assert_same(fast, slow):
    for name in FIELDS:
        a, b = getattr(fast, name), getattr(slow, name)
        assert a.shape == b.shape and np.array_equal(a, b), name
        if a.dtype.kind == "f":
            assert np.array_equal(np.signbit(a), np.signbit(b)), name
    assert fast.group_names == slow.group_names


def outcome(raw: bytes):
    """``("fast", doc)`` when the vectorized parser takes the text (checked against the line-by-line parser), else
    ``("slow", doc or MeshError)``."""
    text = prepare_text(raw)
    try:
        slow = parse_lines(Path("x.obj"), text)
    except MeshError as exc:
        slow = exc
    try:
        fast = parse_fast(text)
    except NotFast:
        return "slow", slow
    assert not isinstance(slow, MeshError), f"the fast parser took a file the reference refuses: {slow}"
    assert_same(fast, slow)
    return "fast", fast


def random_obj(rng) -> bytes:
    """A valid OBJ file with a random mix of what exporters write."""
    lines, nv, nt = [], 0, 0
    form = int(rng.integers(0, 5))  # one corner form for the file, or (4) mixed
    for _ in range(int(rng.integers(1, 40))):
        r = rng.random()
        if r < 0.3:
            values = rng.normal(size=int(rng.choice([3, 3, 3, 4, 6]))) * 10.0 ** rng.integers(-3, 4)
            lines.append("v " + " ".join("%.*f" % (int(rng.integers(0, 7)), x) if rng.random() < 0.8 else repr(float(x))
                                         for x in values))
            nv += 1
        elif r < 0.5:
            lines.append("vt " + " ".join("%.4f" % x for x in rng.random(int(rng.choice([1, 2, 2, 3])))))
            nt += 1
        elif r < 0.8 and nv:
            f = form if form < 4 else int(rng.integers(0, 4))
            corners = []
            for _ in range(int(rng.choice([3, 4, 5, 7]))):
                v = int(rng.integers(1, nv + 1))
                v = v if rng.random() < 0.8 else v - nv - 1
                t = int(rng.integers(1, nt + 1)) if nt else None
                if t is not None and rng.random() < 0.2:
                    t -= nt + 1
                if t is None:
                    corners.append(f"{v}//1" if f == 3 else str(v))
                else:
                    corners.append([str(v), f"{v}/{t}", f"{v}/{t}/1", f"{v}//1"][f])
            lines.append("f " + " ".join(corners) + (" # comment" if rng.random() < 0.1 else ""))
        else:
            lines.append(str(rng.choice(["g a", "g b c", "g", "o obj", "s 1", "usemtl m", "vn 0 0 1", "# note", "",
                                         "   ", "mtllib x.mtl", "  v 1 2 3" if nv else "l 1 2", "\tvt 0.5 0.5"])))
    text = str(rng.choice(["\n", "\r\n"])).join(lines)
    return (("\ufeff" if rng.random() < 0.3 else "") + text).encode("utf-8")


def test_random_valid_files_take_the_fast_path_and_agree():
    rng = np.random.default_rng(20260)
    for _ in range(400):
        raw = random_obj(rng)
        how, _ = outcome(raw)
        assert how == "fast", raw


def test_mutated_files_agree_or_fall_back():
    rng = np.random.default_rng(7)
    alphabet = b"0123456789 ./-+eE\n\t#\\vtfgo\rnax_"
    seen = {"fast": 0, "slow": 0}
    for _ in range(400):
        data = bytearray(random_obj(rng))
        for _ in range(int(rng.integers(1, 4))):
            i = int(rng.integers(0, len(data) + 1))
            op = rng.integers(0, 3)
            if op == 0 and i < len(data):
                data[i] = alphabet[int(rng.integers(0, len(alphabet)))]
            elif op == 1:
                del data[i:i + int(rng.integers(1, 4))]
            else:
                data[i:i] = bytes(alphabet[j] for j in rng.integers(0, len(alphabet), int(rng.integers(1, 4))))
        seen[outcome(bytes(data))[0]] += 1
    assert seen["fast"] > 60 and seen["slow"] > 60


@pytest.mark.parametrize("text", [
    "v 1 2 3\nv nan 0 0\nv 0 1 0\nf 1 2 3\n",          # nan: Python's float() reads it
    "v 1_0 2 3\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",          # digits grouped with _
    "v 1 2 3\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1 2 3/1/1/1\n",  # four fields in a corner
    "v 1 2 3\nv 1 0 0\nv 0 1 0\nf 1 2 +3\n",           # explicit sign
    "v 1.0000000000000000001 2 3\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",  # more digits than a double holds
    "v 1 2 3\nv 1 0 0\nv 0 1 0\nf 1 2 00000000000000000000000003\n",
])
def test_unusual_spellings_read_the_same(text):
    how, doc = outcome(text.encode())
    assert not isinstance(doc, MeshError) and doc.n_polygons == 1


def test_numbers_are_parsed_exactly():
    values = ["0", "-0", "-0.0", "1.5", "-.5", "5.", "0.1", "0.3", "123456.789012", "-999999999.999999",
              "1e-3", "2.5E+7", "0.000001", "3.14159265358979"]
    text = "".join(f"v {values[i]} {values[(i + 1) % len(values)]} {values[(i + 2) % len(values)]}\n"
                   for i in range(len(values))) + "f 1 2 3\n"
    how, doc = outcome(text.encode())
    assert how == "fast"
    expected = [[float(values[(i + k) % len(values)]) for k in range(3)] for i in range(len(values))]
    assert doc.positions.tolist() == expected
    assert np.array_equal(np.signbit(doc.positions), np.signbit(np.array(expected)))


def test_whole_line_comments_and_indent_stay_fast():
    how, doc = outcome(b"# header\n  v 0 0 0\n\tv 1 0 0\nv 0 1 0\n# more\n f 1 2 3\n")
    assert how == "fast" and doc.corner_v.tolist() == [0, 1, 2]
