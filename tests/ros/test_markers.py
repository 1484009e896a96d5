"""/swarm/markers from the world node: the arena once per episode, the agents every
``marker_every`` steps and at each episode's end, at the poses of the same step."""

from geometry_msgs.msg import PoseArray
from rclpy.qos import QoSProfile
from visualization_msgs.msg import MarkerArray

from swarm_nf_ros.ros import convert
from swarm_nf_ros.ros.topics import MARKERS, POSES, SCENE_QOS, STEP_QOS


def _listen(node, arrays, poses):
    node.create_subscription(MarkerArray, MARKERS, arrays.append, STEP_QOS)
    node.create_subscription(PoseArray, POSES, poses.append, STEP_QOS)


def _stamp(msg):
    return convert.stamp_ns(msg.header.stamp)


def test_markers_follow_the_poses_every_marker_every_steps(swarm_system):
    arrays, poses = [], []
    with swarm_system("paper-b-swarm", episodes=2, seed=1, overrides=["world.max_steps=33"],
                      world_params={"marker_every": 5}) as system:
        _listen(system.world, arrays, poses)
        result = system.wait_finished(timeout_s=60)
        total = sum(e.steps for e in result.episodes) + len(result.episodes)
        system.wait_until(lambda: len(poses) == total, 5, "every pose")
        late = []  # a viewer that joins after the run: the arena's writer still holds one
        deep = QoSProfile(depth=500, reliability=SCENE_QOS.reliability,
                          durability=SCENE_QOS.durability)
        system.world.create_subscription(MarkerArray, MARKERS, late.append, deep)
        system.wait_until(lambda: any(a.markers[0].ns == "arena" for a in late), 5,
                          "the arena for a late viewer")
    assert all(e.steps == 33 for e in result.episodes)  # capped: every frame is a multiple of 5
    arenas = [a for a in arrays if {m.ns for m in a.markers} == {"arena"}]
    frames = [a for a in arrays if a not in arenas]
    by_stamp = {_stamp(p): convert.poses_from_msg(p) for p in poses}
    starts = sorted(by_stamp)[:: 34]  # each episode: its start pose and 33 steps
    assert [_stamp(a.markers[0]) for a in arenas] == starts
    per_episode = [k for k in range(34) if k % 5 == 0] + [33]
    assert [_stamp(f.markers[0]) for f in frames] == [s + k * 100_000_000 for s in starts
                                                      for k in per_episode]
    for frame in frames:
        spheres = sorted((m.id, (m.pose.position.x, m.pose.position.y))
                         for m in frame.markers if m.ns == "agents")
        assert [xy for _, xy in spheres] == by_stamp[_stamp(frame.markers[0])]
        assert all(m.header.frame_id == "arena" for m in frame.markers)
        labels = sorted(m.text for m in frame.markers if m.ns == "labels")
        assert labels == ["0", "1"]
    assert [a for a in late if a.markers[0].ns == "arena"] == [arenas[-1]]


def test_marker_every_zero_sends_the_arena_only(swarm_system):
    arrays, poses = [], []
    with swarm_system("paper-b-swarm", episodes=2, overrides=["world.max_steps=20"],
                      world_params={"marker_every": 0}) as system:
        _listen(system.world, arrays, poses)
        system.wait_finished(timeout_s=60)
        system.wait_until(lambda: len(arrays) >= 2, 5, "two arenas")
        assert system.world.markers.frames == 0
    assert [{m.ns for m in a.markers} for a in arrays] == [{"arena"}, {"arena"}]
