"""The ROS 2 side: thin nodes around the core and the world. The only package importing rclpy.

Its protocol modules import no rclpy, so they are tested without a ROS graph and the bag tools
share them: :mod:`~swarm_nf_ros.ros.names` (topics, statuses), :mod:`~swarm_nf_ros.ros.events`
(the episode events), :mod:`~swarm_nf_ros.ros.lockstep` (the world's stepping),
:mod:`~swarm_nf_ros.ros.pairing` (an agent's stamp pairing). The nodes convert messages in
:mod:`~swarm_nf_ros.ros.convert` only.
"""
