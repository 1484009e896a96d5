"""Where the recorder's threads run (swarm_nf_ros.ros.recorder_priority): when the policy leaves
the background and goes back, with explicit times; then the watch itself, in a process of its
own, as the kernel allows it and as it refuses it."""

import ctypes
import json
import os
import resource
import subprocess
import sys
import textwrap

import pytest

from swarm_nf_ros.ros.recorder_priority import (
    HOLD_S,
    LAG_S,
    MAX_HOLD_S,
    SETTLED_S,
    STALL_S,
    BackgroundPolicy,
    Priority,
)

BACKGROUND, NORMAL = Priority.BACKGROUND, Priority.NORMAL


def test_it_stays_in_the_background_while_the_recorder_keeps_up():
    policy = BackgroundPolicy(0.0)
    for k in range(100):
        assert policy.update(k * 0.02, STALL_S, LAG_S) is None
    assert policy.priority is BACKGROUND and policy.switches == 0


@pytest.mark.parametrize("stalled, lag", [(STALL_S * 1.5, 0.0), (0.01, LAG_S * 1.5)])
def test_a_starved_or_lagging_recorder_leaves_it_at_once(stalled, lag):
    policy = BackgroundPolicy(0.0)
    assert policy.update(1.0, stalled, lag) is NORMAL
    assert policy.switches == 1 and policy.hold_s == HOLD_S


def test_it_goes_back_once_the_stint_is_over_and_it_has_caught_up():
    policy = BackgroundPolicy(0.0)
    policy.update(1.0, 1.0, 0.0)
    assert policy.update(1.0 + HOLD_S - 0.01, 0.0, 0.0) is None, "the stint is not over"
    assert policy.update(1.0 + HOLD_S, 0.0, LAG_S * 0.75) is None, "not caught up yet"
    assert policy.update(1.0 + HOLD_S + 0.1, 0.0, 0.0) is BACKGROUND
    assert policy.normal_total(5.0) == pytest.approx(HOLD_S + 0.1)


def test_the_stints_double_while_the_background_does_not_last_and_start_over_once_it_does():
    policy = BackgroundPolicy(0.0)
    now, holds = 1.0, []
    for _ in range(9):  # starved again right after each return
        assert policy.update(now, 1.0, 0.0) is NORMAL
        holds.append(policy.hold_s)
        now += policy.hold_s + 0.01
        assert policy.update(now, 0.0, 0.0) is BACKGROUND
        now += 0.1
    assert holds == [min(HOLD_S * 2**k, MAX_HOLD_S) for k in range(9)]
    now += SETTLED_S
    assert policy.update(now, 1.0, 0.0) is NORMAL and policy.hold_s == HOLD_S


_WATCH = textwrap.dedent("""
    import json, os, sys, threading, time
    from swarm_nf_ros.ros import recorder_priority as rp

    rp.HOLD_S = 0.3
    state = {"stalled": 0.0}
    watch = rp.PriorityWatch(lambda now: (state["stalled"], 0.0))
    workers = [threading.Thread(target=time.sleep, args=(30,), daemon=True) for _ in range(3)]
    for w in workers:
        w.start()

    def policies():
        out = {}
        for tid in os.listdir("/proc/self/task"):
            try:
                out[tid] = os.sched_getscheduler(int(tid))
            except ProcessLookupError:
                pass
        return out

    def settle(want, timeout=10.0):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            seen = policies()
            if want(seen):
                return seen
            time.sleep(0.02)
        return policies()

    report = {}
    watch.start()
    end = time.monotonic() + 10
    while not watch.notices and time.monotonic() < end:
        time.sleep(0.01)
    if watch.policy is None:  # refused: nothing more to watch
        watch.stop()
        report["background"] = report["stopped"] = sorted(policies().values())
        report["notices"] = list(watch.notices)
        report["summary"] = watch.summary(time.monotonic())
        print(json.dumps(report))
        sys.exit()
    idle = settle(lambda seen: list(seen.values()).count(rp.os.SCHED_IDLE) >= 4)
    report["background"] = sorted(idle.values())
    state["stalled"] = 1.0  # the recorder stops taking its messages
    report["lagging"] = sorted(settle(lambda seen: rp.os.SCHED_IDLE not in seen.values()).values())
    state["stalled"] = 0.0
    report["caught_up"] = sorted(settle(
        lambda seen: list(seen.values()).count(rp.os.SCHED_IDLE) >= 4).values())
    watch.stop()
    report["stopped"] = sorted(policies().values())
    report["notices"] = list(watch.notices)
    report["summary"] = watch.summary(time.monotonic())
    print(json.dumps(report))
""")


def _watch(preexec=None) -> dict:
    out = subprocess.run([sys.executable, "-c", _WATCH], capture_output=True, text=True,
                         timeout=60, preexec_fn=preexec)
    assert out.returncode == 0, out.stderr[-2000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def _no_leaving_idle() -> None:
    """In the child: what an ordinary user has, no CAP_SYS_NICE and RLIMIT_NICE 0."""
    resource.setrlimit(resource.RLIMIT_NICE, (0, 0))
    if os.geteuid() == 0:  # root: drop CAP_SYS_NICE from what the child's exec gets
        if ctypes.CDLL(None, use_errno=True).prctl(24, 23, 0, 0, 0) != 0:  # PR_CAPBSET_DROP
            raise OSError(ctypes.get_errno(), "prctl(PR_CAPBSET_DROP, CAP_SYS_NICE)")


def _refused_here() -> str:
    """Why this process's user may not leave SCHED_IDLE ("" if it may), asked in a child."""
    out = subprocess.run(
        [sys.executable, "-c", "from swarm_nf_ros.ros.recorder_priority import "
         "leave_idle_refused as r; print(r() or '')"], capture_output=True, text=True, timeout=30)
    return out.stdout.strip()


def test_the_watch_moves_the_process_to_sched_idle_and_back_as_it_lags():
    refused = _refused_here()
    if refused:  # an ordinary user: the test below covers what the recorder does then
        pytest.skip(f"needs CAP_SYS_NICE or RLIMIT_NICE >= 20: {refused}")
    idle, other = os.SCHED_IDLE, os.SCHED_OTHER
    report = _watch()
    # Every thread but the watch's own in the background; all at normal priority while it
    # lags; back again; at normal priority for good once stopped.
    assert report["background"].count(idle) == len(report["background"]) - 1
    assert report["background"].count(other) == 1
    assert set(report["lagging"]) == {other}
    assert report["caught_up"].count(idle) == len(report["caught_up"]) - 1
    assert set(report["stopped"]) == {other}
    notices = report["notices"]
    assert notices[0].startswith("recording in the background (SCHED_IDLE")
    assert any(n.startswith("lagging (nothing taken for") for n in notices), notices
    assert "caught up: back in the background" in notices
    assert report["summary"].startswith("left the background 1 time(s) for lagging")


def test_where_the_kernel_does_not_let_it_leave_sched_idle_it_records_at_normal_priority():
    report = _watch(_no_leaving_idle)
    # Only the watch's thread tried SCHED_IDLE, and ended; no other thread went there.
    assert set(report["background"]) == set(report["stopped"]) == {os.SCHED_OTHER}
    assert len(report["background"]) == 4  # the main thread and the three workers
    assert report["notices"] == [
        "the kernel does not let this process leave SCHED_IDLE (Operation not permitted: it "
        "needs CAP_SYS_NICE or RLIMIT_NICE >= 20): recording at normal priority"]
    assert report["summary"] is None
