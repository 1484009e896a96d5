"""`swarm-nf bag info` and `bag recover` on files that are no bag: one ERROR line, exit 2."""

import os

from swarm_nf_ros.cli import main

MAGIC = b"\x89MCAP0\r\n"


def _error_lines(capsys):
    return [line for line in capsys.readouterr().err.splitlines() if line.strip()]


def test_info_on_mcap_magic_at_both_ends_and_garbage_between_is_one_line(tmp_path, capsys):
    path = tmp_path / "middle.mcap"
    path.write_bytes(MAGIC + os.urandom(4096) + MAGIC)
    assert main(["bag", "info", str(path)]) == 2
    (err,) = _error_lines(capsys)
    assert err.startswith(f"ERROR: {path}: "), err


def test_recover_on_garbage_writes_nothing_and_is_one_line(tmp_path, capsys):
    for name, data in [("garbage.mcap", os.urandom(4096)),
                       ("middle.mcap", MAGIC + os.urandom(4096) + MAGIC)]:
        path, out = tmp_path / name, tmp_path / f"out-{name}"
        path.write_bytes(data)
        assert main(["bag", "recover", str(path), str(out)]) == 2
        (err,) = _error_lines(capsys)
        assert err.startswith(f"ERROR: {path}: "), err
        assert not out.exists()
