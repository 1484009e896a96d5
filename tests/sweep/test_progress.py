import io

from swarm_nf_ros.sweep.progress import CellProgress


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def test_off_a_terminal_a_line_at_most_every_interval_and_one_at_the_end():
    stream, clock = io.StringIO(), Clock()
    bar = CellProgress(10, "s", stream, bar=False, interval_s=5.0, clock=clock)
    for _ in range(4):
        clock.t += 1.0
        bar.update(done=1, running=2)
    assert stream.getvalue() == ""
    clock.t += 1.0
    bar.update(failed=1, running=2)
    assert stream.getvalue() == "s: 4/10 cells done, 2 running, 1 failed, ETA 0m05s\n"
    clock.t += 1.0
    bar.update(done=5, running=0)
    bar.close()
    assert stream.getvalue().splitlines()[-1] == "s: 9/10 cells done, 0 running, 1 failed"
    bar.close()
    assert len(stream.getvalue().splitlines()) == 2
