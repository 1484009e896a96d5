"""Messages the recorder never got, counted from the writers' sequence numbers (no DDS)."""

from swarm_nf_ros.ros.recorder_loss import LostMessages


def test_one_writer_in_order_loses_nothing_and_a_gap_is_counted():
    losses = LostMessages()
    assert [losses.taken("/clock", k) for k in (1, 2, 3)] == [0, 0, 0]
    assert losses.taken("/clock", 7) == 3
    assert losses.taken("/clock", 8) == 0
    assert losses.lost == {"/clock": 3} and losses.total == 3


def test_a_first_message_past_one_is_a_late_join_not_a_loss():
    losses = LostMessages()
    assert losses.taken("/x", 51) == 0  # the history a late reader gets begins there
    assert losses.taken("/x", 52) == 0 and losses.total == 0


def test_two_writers_of_a_topic_interleaved_lose_nothing():
    """The arena's markers and the agents' frames share /swarm/markers: their numbers run
    side by side, and either may come first."""
    losses = LostMessages()
    for k in (1, 1, 2, 3, 4, 2, 5, 6, 3, 7):
        assert losses.taken("/swarm/markers", k) == 0
    assert losses.total == 0


def test_a_gap_in_one_of_two_writers_goes_to_the_nearest_lower_one():
    losses = LostMessages()
    for k in (1, 2, 3):  # the frames
        losses.taken("/swarm/markers", k)
    losses.taken("/swarm/markers", 1)  # the arena
    assert losses.taken("/swarm/markers", 9) == 5  # frames 4-8 lost
    assert losses.taken("/swarm/markers", 2) == 0  # the arena goes on
    assert losses.lost == {"/swarm/markers": 5}


def test_a_new_process_starts_again_at_one():
    losses = LostMessages()
    for k in range(1, 40):
        losses.taken("/agent_0/action", k)
    for k in range(1, 5):  # a respawned agent's new writer
        assert losses.taken("/agent_0/action", k) == 0
    assert losses.taken("/agent_0/action", 6) == 1  # the gap after the nearest lower (4)
    assert losses.lost == {"/agent_0/action": 1}


def test_topics_are_counted_apart_and_unnumbered_messages_ignored():
    losses = LostMessages()
    losses.taken("/a", 1)
    losses.taken("/b", 1)
    assert losses.taken("/a", 3) == 1
    assert losses.taken("/b", None) == 0 and losses.taken("/b", 0) == 0
    assert losses.taken("/b", 2) == 0
    assert losses.lost == {"/a": 1}
