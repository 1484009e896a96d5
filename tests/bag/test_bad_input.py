"""`swarm-nf bag info` and `bag recover` on files that are no bag: one ERROR line, exit 2."""

import os

import yaml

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


def _clock_bag(root, name, n=20_000):
    from tests.bag.test_bag import _write

    return _write(root, name, n)


def test_a_file_of_just_the_magic_is_one_line_for_every_command(tmp_path, capsys):
    path = tmp_path / "eight.mcap"
    path.write_bytes(MAGIC)
    for argv in (["info"], ["episodes"], ["export", "--topic", "/clock"],
                 ["plot", "--out", str(tmp_path / "png")], ["recover", str(tmp_path / "out")]):
        command, *rest = argv
        assert main(["bag", command, str(path), *rest]) == 2
        assert _error_lines(capsys) == [f"ERROR: {path}: 8 bytes, cut off before its first record"]
    assert not (tmp_path / "out").exists()


def test_custom_data_that_is_not_a_map_is_one_line_and_the_rest_is_reported(tmp_path, capsys):
    bag = _clock_bag(tmp_path, "b", 10)
    meta = bag / "metadata.yaml"
    doc = yaml.safe_load(meta.read_text())
    doc["rosbag2_bagfile_information"]["custom_data"] = [1, 2]
    meta.write_text(yaml.safe_dump(doc))
    assert main(["bag", "info", str(bag)]) == 2
    out = capsys.readouterr()
    assert "Messages:          10" in out.out and "Scenario:          test" in out.out
    assert out.err.splitlines() == [f"ERROR: {meta}: custom_data is a list, not a map; left out"]


def test_a_deeply_nested_metadata_file_is_one_line(tmp_path, capsys):
    bag = _clock_bag(tmp_path, "b", 10)
    (bag / "metadata.yaml").write_text("[" * 100_000 + "]" * 100_000)
    assert main(["bag", "episodes", str(bag)]) == 2
    assert _error_lines(capsys) == [
        f"ERROR: {bag / 'metadata.yaml'}: not rosbag2 metadata (not YAML: exceeded maximum "
        "nesting depth)"]


def test_plot_refuses_episodes_that_are_no_numbers(tmp_path, capsys):
    bag = _clock_bag(tmp_path, "b", 10)
    assert main(["bag", "plot", str(bag), "--episodes", "1,last"]) == 2
    assert _error_lines(capsys) == [
        "ERROR: --episodes '1,last': not a list of episode numbers such as 1,300"]


def test_recover_onto_a_full_disk_is_one_line_and_keeps_nothing(tmp_path, capsys, monkeypatch):
    """On a 64 KiB tmpfs (the tests run as root), else with ENOSPC injected: the disk full
    from the start, and full half way through."""
    import errno
    import subprocess

    from swarm_nf_ros.bag import writer as bag_writer
    from tests.ros.test_disk_full import _fill

    broken = _clock_bag(tmp_path, "broken")
    before = (broken / "broken_0.mcap").read_bytes()
    disk = tmp_path / "disk"
    disk.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(disk)],
                             capture_output=True).returncode == 0
    try:
        if not mounted:
            def full(self, topic, data, log_time_ns):
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

            monkeypatch.setattr(bag_writer.BagWriter, "write", full)
        assert main(["bag", "recover", str(broken), str(disk / "half")]) == 2
        assert _error_lines(capsys) == [
            f"ERROR: {disk / 'half'}: cannot write the recovered bag (No space left on device "
            f"(ENOSPC)); nothing kept, {broken} is unchanged"]
        assert not (disk / "half").exists()
        if mounted:
            _fill(disk)
            assert main(["bag", "recover", str(broken), str(disk / "full")]) == 2
            (err,) = _error_lines(capsys)
            assert err.startswith(f"ERROR: {disk / 'full'}: cannot write the recovered bag (only ")
            assert not (disk / "full").exists()
    finally:
        if mounted:
            subprocess.run(["umount", "-l", str(disk)], check=False)
    assert (broken / "broken_0.mcap").read_bytes() == before
