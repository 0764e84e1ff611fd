"""Atomic writes: a crash while writing leaves the previous file intact and no debris."""

import json

import pytest

from deepcsrl.io import write_atomic, write_json


def test_failed_write_keeps_the_last_good_file(tmp_path):
    path = tmp_path / "checkpoint.pt"
    write_json(path, {"steps": 1})

    def crash(temporary):
        with open(temporary, "w") as file:
            file.write("half a checkpo")
        raise KeyboardInterrupt  # e.g. Ctrl-C in the middle of torch.save

    with pytest.raises(KeyboardInterrupt):
        write_atomic(path, crash)
    assert json.loads(path.read_text()) == {"steps": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["checkpoint.pt"]


def test_json_refuses_nan(tmp_path):
    with pytest.raises(ValueError):
        write_json(tmp_path / "x.json", {"value": float("nan")})
    assert not list(tmp_path.iterdir())
