import json
import math
import tomllib

from adpilot.io import atomic_write_text, dumps_toml, write_json


def test_toml_writer_round_trip():
    data = {
        "a": 1,
        "b": 2.5,
        "c": math.inf,
        "s": 'he said "x"',
        "flag": True,
        "lst": [1.0, 2.0],
        "none": None,
        "t": {"x": 1, "u": {"deep": "yes"}},
        "arr": [{"k": 1}, {"k": 2}],
    }
    back = tomllib.loads(dumps_toml(data))
    expected = {k: v for k, v in data.items() if v is not None}
    assert back == expected


def test_atomic_write_leaves_no_temporaries(tmp_path):
    p = tmp_path / "sub" / "f.txt"
    atomic_write_text(p, "one")
    atomic_write_text(p, "two")
    assert p.read_text() == "two"
    assert [q.name for q in p.parent.iterdir()] == ["f.txt"]


def test_json_nan_is_null(tmp_path):
    p = tmp_path / "m.json"
    write_json(p, {"x": float("nan"), "y": [1.0, float("inf")]})
    assert json.loads(p.read_text()) == {"x": None, "y": [1.0, None]}
