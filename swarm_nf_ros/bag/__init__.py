"""rosbag2-layout MCAP bags: writing, reading, inspecting. No rclpy."""
