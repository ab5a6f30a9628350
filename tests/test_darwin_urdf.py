"""Darwin's URDF in a real viser server, as a browser receives it: every joint frame where yourdfpy
puts it, after the first pose and after moves of some joints only."""
from __future__ import annotations

import numpy as np
import pytest
import viser
import viser.transforms as tf
import yourdfpy

from app.darwin_urdf import DarwinUrdf
from robot.model import URDF_PATH
from viser_client import ViserTestClient


@pytest.fixture
def darwin():
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    client = ViserTestClient(server.get_port())
    try:
        urdf = yourdfpy.URDF.load(str(URDF_PATH), build_scene_graph=True, load_meshes=True)
        yield server, client, urdf, DarwinUrdf(server, urdf, root_node_name="/darwin")
    finally:
        client.close()
        server.stop()


def _all_received(server, client, marker: str) -> None:
    """Wait until the client has everything sent so far (messages arrive in order: a node added last)."""
    server.scene.add_frame(marker, show_axes=False)
    client.wait_for(lambda: marker in client.scene, what=marker)


def _pose_errors(client, urdf, frames, q) -> float:
    urdf.update_cfg(q)
    worst = 0.0
    for joint, handle in zip(urdf.joint_map.values(), frames):
        T = urdf.get_transform(joint.child, joint.parent)
        node = client.scene[handle.name]
        R = tf.SO3(np.asarray(node["wxyz"] or (1.0, 0.0, 0.0, 0.0))).as_matrix()
        worst = max(worst, np.abs(R - T[:3, :3]).max(), np.abs(np.asarray(node["position"] or (0, 0, 0)) - T[:3, 3]).max())
    return worst


def test_joint_frames_are_where_yourdfpy_puts_them(darwin):
    server, client, urdf, robot = darwin
    names = urdf.actuated_joint_names
    rng = np.random.default_rng(3)
    q = rng.uniform(-1.0, 1.0, len(names))
    for step in range(4):
        robot.update_cfg(q)
        _all_received(server, client, f"/marker{step}")
        assert _pose_errors(client, urdf, robot._joint_frames, q) < 1e-9
        q = q.copy()
        q[rng.choice(len(names), 3, replace=False)] += rng.uniform(-0.5, 0.5, 3)   # a few joints move
