import hashlib
import os
import shutil
from glob import glob
from pathlib import Path

import numpy
from Cython.Build import cythonize
from setuptools import Extension, find_packages, setup
from setuptools.command.build_ext import build_ext

package_name = "swarm_nf_ros"


def _compiled(module: str) -> Extension:
    """One compiled module; its build records the SHA-256 of its source (swarm_nf_ros/_compiled.py
    refuses a build older than the source)."""
    source = f"{package_name}/{module.replace('.', '/')}.pyx"
    digest = hashlib.sha256((Path(__file__).parent / source).read_bytes()).hexdigest()
    return Extension(
        f"{package_name}.{module}",
        [source],
        include_dirs=[numpy.get_include()],  # numpy/random/bitgen.h: Eq. 6 draws from the Generator
        define_macros=[("SWARM_NF_SOURCE_SHA256", f'"{digest}"')],
        # No fused multiply-add and no reassociation, whatever CFLAGS say: the numbers are the same
        # on every machine and the same as the equations' left-to-right sums.
        extra_compile_args=["-O2", "-ffp-contract=off", "-fno-fast-math"],
    )


class BuildExt(build_ext):
    """In-place builds put each compiled module in place by a rename, never by rewriting the
    file: a process that has the old module loaded goes on running it."""

    def copy_file(self, infile, outfile, *args, **kwargs):  # type: ignore[no-untyped-def]
        if not (self.inplace and str(outfile).endswith(".so")):
            return super().copy_file(infile, outfile, *args, **kwargs)
        tmp = f"{outfile}.{os.getpid()}.tmp"
        shutil.copy2(infile, tmp)
        os.replace(tmp, outfile)
        return outfile, True


setup(
    name=package_name,
    cmdclass={"build_ext": BuildExt},
    version="0.1.0",
    packages=find_packages(include=[package_name, f"{package_name}.*"]),
    package_data={package_name: ["py.typed", "ros/data/*.xml", "core/*.pyi", "world/*.pyi"]},
    ext_modules=cythonize(
        [_compiled("core._learner"), _compiled("world._physics")], language_level=3, quiet=True
    ),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{package_name}"]),
        (f"share/{package_name}", ["package.xml"]),
        # the presets' YAML examples and the Foxglove layout; the launch file, once there is one
        (f"share/{package_name}/config", sorted(glob("config/*.yaml") + glob("config/*.json"))),
        (f"share/{package_name}/launch", sorted(glob("launch/*.py"))),
    ],
    python_requires=">=3.11",
    install_requires=[
        "numpy>=2.0", "pyyaml>=6", "matplotlib>=3.8", "tqdm>=4.66", "mcap>=1.2",
        "mcap-ros2-support>=0.5",
        # swarm_nf_ros.env: the worlds as PettingZoo ParallelEnvs, with gymnasium's spaces.
        "pettingzoo>=1.24", "gymnasium>=1.0",
        # The bag's chunk compressions (zstd, the default, and lz4), used by the writer itself.
        "zstandard>=0.22", "lz4>=4",
        # `swarm-nf run --foxglove`: the Foxglove WebSocket protocol (the bridge node). Pinned:
        # the bridge subclasses its server and uses its internals for an outbox per client, to
        # count what it drops for a slow one (foxglove-sdk has no per-client send and no drop
        # count). It is built on websockets' legacy server (deprecated since 14.0; works in 17).
        "foxglove-websocket==0.1.4", "websockets>=13,<18",
    ],
    extras_require={
        "ros": ["ros-jazzy-rclpy[fastrtps]", "ros-jazzy-common-interfaces"],
        "test": ["pytest>=8", "mypy>=1.10", "types-PyYAML", "rosbags>=0.10",
                 # a WebSocket client for the --foxglove tests
                 "websockets>=13",
                 # tests/test_colcon.py builds the package as a ROS user does (colcon-ros:
                 # package.xml and the ament_python build type; colcon-bash: setup.bash)
                 "colcon-core>=0.15", "colcon-ros>=0.5", "colcon-bash>=0.5"],
        # `make build` recompiles the learner in place with these (no isolated build).
        "build": ["Cython>=3.0,<4", "setuptools>=68"],
    },
    zip_safe=False,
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
            "foxglove_bridge = swarm_nf_ros.ros.foxglove_bridge:script",
        ],
    },
)
