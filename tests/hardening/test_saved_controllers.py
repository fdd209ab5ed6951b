"""Saved controllers that are damaged, tampered with, or made for another rudder or ship.

Every case ends with exit status 2 and one line on stderr naming the field, the value and what is
allowed, with no traceback and no output claiming success (:func:`tests.hardening.common.check_refused`).
"""

from __future__ import annotations

import io
import json
import zipfile

import numpy as np
import pytest

from adpilot.control import make_controller
from adpilot.control.saved import save_controller
from adpilot.plant.actuator import rudder_preset
from adpilot.plant.ship import ShipModel
from tests.hardening.common import GOOD_SHIP, check_refused, toml_table


@pytest.fixture(scope="module")
def saved_bytes(tmp_path_factory) -> bytes:
    d = tmp_path_factory.mktemp("saved")
    ship = ShipModel()
    rud = rudder_preset("unlimited")
    c = make_controller("parallel", ship=ship, rudder=rud)
    c.reset(np.random.default_rng(0))
    save_controller(c, d / "c.npz", ship=ship, rudder=rud)
    return (d / "c.npz").read_bytes()


def _members(raw: bytes) -> dict[str, bytes]:
    with zipfile.ZipFile(io.BytesIO(raw)) as z:
        return {n: z.read(n) for n in z.namelist()}


def _rezip(members: dict[str, bytes]) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        for n, b in members.items():
            z.writestr(n, b)
    return buf.getvalue()


def _npy(a: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, a, allow_pickle=False)
    return buf.getvalue()


def _meta_edit(raw: bytes, edit) -> bytes:
    m = _members(raw)
    meta = json.loads(str(np.load(io.BytesIO(m["__meta__.npy"]))))
    edit(meta)
    m["__meta__.npy"] = _npy(np.array(json.dumps(meta)))
    return _rezip(m)


def _array_edit(raw: bytes, name: str, value) -> bytes:
    m = _members(raw)
    if value is None:
        del m[name]
    else:
        m[name] = _npy(value)
    return _rezip(m)


def _damaged(raw: bytes) -> dict[str, bytes]:
    cases: dict[str, bytes] = {}
    for n in (0, 1, 10, 100, len(raw) // 2, len(raw) - 22, len(raw) - 1):
        cases[f"truncated-{n}"] = raw[:n]
    with zipfile.ZipFile(io.BytesIO(raw)) as z:
        info = z.getinfo("__meta__.npy")
    n_name = int.from_bytes(raw[info.header_offset + 26 : info.header_offset + 28], "little")
    n_extra = int.from_bytes(raw[info.header_offset + 28 : info.header_offset + 30], "little")
    start = info.header_offset + 30 + n_name + n_extra  # the metadata member's bytes
    for k, off in enumerate(np.linspace(start + 10, start + info.compress_size - 1, 12).astype(int)):
        b = bytearray(raw)
        b[off] ^= 0x5A
        cases[f"flipped-meta-{k}"] = bytes(b)
    cases["text"] = b"this is not a controller\n"
    cases["zip-without-meta"] = _rezip({"x.npy": _npy(np.zeros(3))})
    cases["meta-not-json"] = _rezip({**_members(raw), "__meta__.npy": _npy(np.array("{not json"))})
    cases["meta-a-list"] = _rezip({**_members(raw), "__meta__.npy": _npy(np.array("[1, 2]"))})

    def setter(key, value):
        return lambda m: m.__setitem__(key, value)

    for key, value in [
        ("format", "something-else"),
        ("format_version", 1),
        ("format_version", "2"),
        ("arrays", [1, 2]),
        ("config", "parallel"),
        ("history", {"a": 1}),
        ("ship", 5),
        ("rudder", "fast"),
        ("sha256", 12),
    ]:
        cases[f"meta-{key}-{value!r}"] = _meta_edit(raw, setter(key, value))
    cases["meta-deleted-sha"] = _meta_edit(raw, lambda m: m.pop("sha256"))
    cases["meta-extra-field"] = _meta_edit(raw, setter("comment", "hello"))
    # tampering that would change behaviour
    cases["tampered-rudder"] = _meta_edit(raw, lambda m: m["rudder"].__setitem__("max_angle_rad", 0.1))
    cases["tampered-ship"] = _meta_edit(raw, lambda m: m["ship"].__setitem__("speed_mps", 4.5))
    cases["tampered-config"] = _meta_edit(raw, lambda m: m["config"].__setitem__("selection", "larger"))
    cases["tampered-history"] = _meta_edit(raw, setter("history", [{"episode": 0}]))
    name = next(n for n in _members(raw) if n.startswith("actor.agent.actor.W0"))
    w = np.load(io.BytesIO(_members(raw)[name]))
    cases["complex-weights"] = _array_edit(raw, name, w.astype(complex))
    cases["int-weights"] = _array_edit(raw, name, w.astype(np.int64))
    cases["nan-weights"] = _array_edit(raw, name, np.full_like(w, np.nan))
    cases["scaled-weights"] = _array_edit(raw, name, w * 2.0)
    cases["wrong-shape"] = _array_edit(raw, name, np.zeros((w.shape[0] + 1, w.shape[1])))
    cases["missing-array"] = _array_edit(raw, name, None)
    cases["extra-array"] = _rezip({**_members(raw), "extra.npy": _npy(np.zeros(2))})
    cases["object-array"] = _array_edit(raw, name, np.array(["a", "b"]))
    return cases


DAMAGED_NAMES = [
    *(f"truncated-{k}" for k in range(7)),
    *(f"flipped-meta-{k}" for k in range(12)),
]


def test_damaged_and_tampered_controllers_are_refused(saved_bytes, tmp_path, capsys):
    cases = _damaged(saved_bytes)
    assert len(cases) >= 45
    commands = [
        lambda f: ["simulate", "--controller", str(f), "--scenario", "turn-90", "--rudder", "unlimited"],
        lambda f: ["reproduce", "--controller", str(f)],
        lambda f: ["train", "--controller", "parallel", "--scenario", "turn-90", "--rudder", "unlimited", "--resume"],
    ]
    n = 0
    for i, (name, data) in enumerate(sorted(cases.items())):
        f = tmp_path / f"{i}.npz"
        f.write_bytes(data)
        cmd = commands[i % 3](f)
        if cmd[0] == "train":
            argv = [*cmd, "--out", str(f)]
        else:
            argv = [*cmd, "--out", str(tmp_path / f"out{i}")]
        err = check_refused(argv, capsys, tmp_path / f"out{i}")
        assert "controller" in err, (name, err)
        if name.startswith("tampered"):
            assert "checksum" in err, (name, err)
        n += 1
        # a refused --resume never overwrites the file
        assert f.read_bytes() == data
    assert n == len(cases)


def test_saved_controller_for_another_rudder_or_ship(saved_bytes, tmp_path, capsys):
    f = tmp_path / "c.npz"
    f.write_bytes(saved_bytes)
    err = check_refused(
        ["simulate", "--controller", str(f), "--scenario", "turn-90", "--rudder", "fast", "--out", str(tmp_path / "o")],
        capsys,
    )
    assert "--rudder" in err and "'fast'" in err and "'unlimited'" in err
    ship = tmp_path / "s.toml"
    ship.write_text(toml_table("ship", {**GOOD_SHIP, "speed_mps": 4.5}))
    err = check_refused(
        [
            "simulate",
            "--controller",
            str(f),
            "--scenario",
            "turn-90",
            "--rudder",
            "unlimited",
            "--particulars",
            str(ship),
            "--out",
            str(tmp_path / "o"),
        ],
        capsys,
    )
    assert "speed_mps = 4.5" in err and "speed_mps = 9;" in err
    err = check_refused(
        [
            "train",
            "--controller",
            "adhdp",
            "--scenario",
            "turn-90",
            "--rudder",
            "unlimited",
            "--resume",
            "--out",
            str(f),
        ],
        capsys,
    )
    assert "--controller" in err
    err = check_refused(
        ["train", "--controller", "parallel", "--scenario", "turn-90", "--rudder", "fast", "--resume", "--out", str(f)],
        capsys,
    )
    assert "--rudder" in err
