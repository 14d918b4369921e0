"""The ROS 2 interop tests: the `omnitrack` program against Cyclone DDS (PyPI `cyclonedds`), and
its bags read by `rosbags` (PyPI). Loopback only: Cyclone on `lo` with multicast off and
127.0.0.1 as its peer; omnitrack with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST."""

import os
import pathlib
import random
import shutil

import pytest

REPO = pathlib.Path(__file__).resolve().parents[3]
CONFIGS = REPO / "configs"

CYCLONE_LOOPBACK = """<CycloneDDS><Domain Id="any"><General><Interfaces><NetworkInterface name="lo"/></Interfaces>
<AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex>
<MaxAutoParticipantIndex>60</MaxAutoParticipantIndex><Peers><Peer address="127.0.0.1"/></Peers></Discovery></Domain></CycloneDDS>"""

# before cyclonedds is imported anywhere: its configuration is read when a domain starts
os.environ["CYCLONEDDS_URI"] = CYCLONE_LOOPBACK


def program() -> pathlib.Path:
    """The `omnitrack` program: $OMNITRACK_BIN, else the workspace's release or debug build."""
    env = os.environ.get("OMNITRACK_BIN")
    candidates = [pathlib.Path(env)] if env else [REPO / "target/release/omnitrack", REPO / "target/debug/omnitrack"]
    for c in candidates:
        if c.is_file():
            return c.resolve()
    found = shutil.which("omnitrack")
    if found:
        return pathlib.Path(found)
    raise RuntimeError("the omnitrack program is needed: cargo build -p omnitrack (or set OMNITRACK_BIN)")


@pytest.fixture
def domain_id():
    """A domain of its own for each test (tests of other runs on the machine stay apart)."""
    return random.randint(1, 200)
