"""The episode events' record: the world's events file, read as the world writes it, and errors
that never hold a foreign message whole."""

import pytest

from swarm_nf_ros.ros.events import (
    EpisodeEnded,
    EpisodeRecord,
    EpisodeStarted,
    EventError,
    EventFileReader,
    RunFinished,
    decode_event,
    event_line,
)


def test_the_events_file_is_read_line_by_line_as_the_world_appends_to_it(tmp_path):
    path = tmp_path / "world.events.jsonl"
    reader = EventFileReader(path)
    assert reader.read() == []  # not written yet
    end = EpisodeEnded(EpisodeRecord(episode=1, steps=7, capped=False, arrivals=(7, None),
                                     timeouts=0))
    first, second = event_line(EpisodeStarted(1), 0, 1.5), event_line(end, 700, 2.0)
    path.write_text(first + second[:10])  # the world is writing its second line
    assert reader.read() == [(1.5, 0, EpisodeStarted(1))]
    with open(path, "a") as fh:
        fh.write(second[10:] + "not json\n" + '{"t": 3, "ns": 1, "kind": "begin", "values": {}}\n'
                 + event_line(RunFinished(1, 8), 800, 3.0))
    assert reader.read() == [(2.0, 700, end), (3.0, 800, RunFinished(1, 8))]
    assert reader.bad == 2


@pytest.mark.parametrize(("kind", "values"), [
    ("x" * 300_000, {}),
    ("start", {"episode": "1", "step": "0", "y" * 300_000: "1"}),
    ("start", {"episode": "z" * 300_000, "step": "0"}),
    ("end", {"episode": "1", "steps": "1", "capped": "n" * 300_000, "arrivals": "",
             "timeouts": "0"}),
])
def test_an_event_error_shows_a_long_value_by_its_start_and_length(kind, values):
    with pytest.raises(EventError) as caught:
        decode_event(kind, values)
    message = str(caught.value)
    assert len(message) < 200 and "(300000 characters)" in message, message
