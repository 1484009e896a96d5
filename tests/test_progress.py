"""The progress display (swarm_nf_ros.progress): a bar only on a terminal."""

import io

from swarm_nf_ros.progress import LineProgress, episode_progress


class _Clock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_a_log_file_gets_a_line_every_interval_not_every_update():
    log, clock = io.StringIO(), _Clock()
    progress = LineProgress(300, "paper-a", log, interval_s=10.0, clock=clock)
    for episode in range(300):
        clock.now = episode * 0.1  # 30 s for the run
        progress.episode_done(steps=100 + episode)
    progress.close()
    lines = log.getvalue().splitlines()
    assert "\r" not in log.getvalue()
    assert lines == [
        "paper-a: 101/300 episodes, last 200 steps",
        "paper-a: 201/300 episodes, last 300 steps",
        "paper-a: 300/300 episodes, last 399 steps",
    ]


def test_a_short_run_in_a_log_prints_one_line_at_the_end():
    log = io.StringIO()
    progress = episode_progress(3, "paper-a", log)
    assert isinstance(progress, LineProgress)
    for _ in range(3):
        progress.episode_done(steps=7)
    progress.close()
    assert log.getvalue() == "paper-a: 3/3 episodes, last 7 steps\n"


def test_nothing_new_nothing_printed_at_the_end():
    log = io.StringIO()
    progress = episode_progress(3, "paper-a", log)
    progress.close()
    assert log.getvalue() == ""


def test_a_terminal_gets_the_bar():
    terminal = _Terminal()
    progress = episode_progress(3, "paper-a", terminal)
    assert not isinstance(progress, LineProgress)
    progress.episode_done(steps=7)
    progress.close()
    assert "paper-a" in terminal.getvalue() and "\r" in terminal.getvalue()
