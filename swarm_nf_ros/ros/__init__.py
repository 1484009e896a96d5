"""The ROS 2 adapters: thin nodes around the core and the world. The only package importing rclpy."""
