"""The Foxglove bridge's log under a client that sends garbage: each bad message is one short
line naming its type and size, never the message itself."""

import io
import json
import logging
import time

import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter

from swarm_nf_ros.ros.foxglove_bridge import FoxgloveBridge
from swarm_nf_ros.ros.testing import poll_until
from tests.ros.test_foxglove_bridge import _client


def test_a_clients_garbage_is_logged_by_type_and_size_never_whole(domain_id):
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    logger = logging.getLogger("swarm_nf_ros.foxglove_bridge.server")
    log = io.StringIO()
    handler = logging.StreamHandler(log)
    bridge = None
    try:
        bridge = FoxgloveBridge(context=context, parameter_overrides=[Parameter("port", value=0)])
        logger.addHandler(handler)
        ws, _channels = _client(bridge.port, time.monotonic() + 30)
        for k in range(20):
            ws.send("x" * 300_000)  # not JSON
            ws.send(b"\x07" + bytes(300_000))  # no such operation
        ws.send(json.dumps({"op": "y" * 300_000}))  # no such op: its name in the error
        poll_until(lambda: log.getvalue().count("\n") >= 41, 30, "41 lines of the bridge's log")
        ws.close()
    finally:
        logger.removeHandler(handler)
        if bridge is not None:
            bridge.destroy_node()
        rclpy.try_shutdown(context=context)
    lines = log.getvalue().splitlines()
    assert max(len(line) for line in lines) <= 320, max(len(line) for line in lines)
    assert len(log.getvalue()) < 20_000
    assert lines.count("Error handling message <a text message of 300000 characters>: "
                       "JSONDecodeError: Expecting value: line 1 column 1 (char 0)") == 20
    assert lines.count("Received binary message with invalid operation 7") == 20
    assert any(line.startswith("Error handling message <a text message of 300010 characters>: "
                               "ValueError: Unrecognized client opcode: yyy")
               and line.endswith("... (cut)") for line in lines), lines[-3:]
