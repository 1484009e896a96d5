from setuptools import find_packages, setup

package_name = "swarm_nf_ros"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(include=[package_name, f"{package_name}.*"]),
    package_data={package_name: ["py.typed", "ros/data/*.xml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{package_name}"]),
        (f"share/{package_name}", ["package.xml"]),
    ],
    python_requires=">=3.11",
    install_requires=[
        "numpy>=1.26", "pyyaml>=6", "matplotlib>=3.8", "tqdm>=4.66", "mcap>=1.2",
        "mcap-ros2-support>=0.5",
    ],
    extras_require={
        "ros": ["ros-jazzy-rclpy[fastrtps]", "ros-jazzy-common-interfaces"],
        "test": ["pytest>=8", "mypy>=1.10", "types-PyYAML", "rosbags>=0.10"],
    },
    zip_safe=True,
    maintainer="swarm_nf_ros developers",
    maintainer_email="swarm-nf-ros@users.noreply.github.com",
    description="Neuro-fuzzy actor-critic swarm learning (Kuremoto et al.) as ROS 2 nodes.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "swarm-nf = swarm_nf_ros.cli:script",
            "world_node = swarm_nf_ros.ros.world_node:script",
            "agent_node = swarm_nf_ros.ros.agent_node:script",
            "recorder = swarm_nf_ros.ros.recorder:script",
        ],
    },
)
