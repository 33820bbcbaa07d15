"""The live view of a campaign (`trical measure --live`, `SimCell.measure(live=...)`) and
its MCAP trace, read by independent parties: a WebSocket client speaking the Foxglove
WebSocket protocol (`websocket-client`), Google's protobuf runtime on the schemas the server
advertises, and the official `mcap` reader (with `mcap-protobuf-support`).

The robot's frames are checked by composing the published transforms and comparing the
result with the model's FK from numpy's side; the crash safety of the file by killing a
campaign with SIGKILL and reading what it left.
"""

from __future__ import annotations

import base64
import json
import os
import signal
import socket
import struct
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

import trical

websocket = pytest.importorskip("websocket")
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory  # noqa: E402
from mcap.reader import NonSeekingReader, make_reader  # noqa: E402
from mcap_protobuf.decoder import DecoderFactory  # noqa: E402

SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
# Capabilities through which a client could send something to the cell.
COMMANDING = {"clientPublish", "services", "parameters", "parametersSubscribe", "assets"}
FRAMES = ["base", "link_1", "link_2", "link_3", "link_4", "link_5", "link_6", "tcp"]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def protobuf_class(schema_name: str, schema_b64: str):
    """The message class of an advertised protobuf schema (a FileDescriptorSet)."""
    fds = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(schema_b64))
    pool = descriptor_pool.DescriptorPool()
    for f in fds.file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema_name))


def quat_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def compose(transforms) -> np.ndarray:
    """The world pose of the last frame of a chain of FrameTransforms, 4x4, metres."""
    t = np.eye(4)
    for tf in transforms:
        rel = np.eye(4)
        r = tf.rotation
        rel[:3, :3] = quat_matrix(r.x, r.y, r.z, r.w)
        rel[:3, 3] = [tf.translation.x, tf.translation.y, tf.translation.z]
        t = t @ rel
    return t


class FoxgloveClient:
    """A subscriber of every channel a Foxglove WebSocket server advertises."""

    def __init__(self, port: int) -> None:
        self.ws = websocket.create_connection(
            f"ws://127.0.0.1:{port}", subprotocols=SUBPROTOCOLS, timeout=10
        )
        self.server_info: dict = {}
        self.channels: dict[int, dict] = {}
        self.by_sub: dict[int, dict] = {}
        self.messages: dict[str, list[bytes]] = {}
        self.closed = False

    def _handle(self, m: str | bytes) -> None:
        if isinstance(m, str):
            msg = json.loads(m)
            if msg["op"] == "serverInfo":
                self.server_info = msg
            elif msg["op"] == "advertise":
                subs = []
                for ch in msg["channels"]:
                    sid = len(self.channels) + 1
                    self.channels[ch["id"]] = ch
                    self.by_sub[sid] = ch
                    subs.append({"id": sid, "channelId": ch["id"]})
                self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
        elif m[0] == 0x01:  # message data: op, subscription id, timestamp, payload
            sid, _t = struct.unpack_from("<IQ", m, 1)
            topic = self.by_sub[sid]["topic"]
            self.messages.setdefault(topic, []).append(bytes(m[13:]))

    def pump(self, timeout: float) -> None:
        """Handle what arrives within `timeout` s (until the server closes)."""
        end = time.monotonic() + timeout
        while not self.closed:
            left = end - time.monotonic()
            if left <= 0:
                return
            self.ws.settimeout(left)
            try:
                m = self.ws.recv()
                if not m:  # a close frame: the server closed the connection
                    self.closed = True
                    return
                self._handle(m)
            except websocket.WebSocketTimeoutException:
                return
            except (websocket.WebSocketConnectionClosedException, ConnectionError, OSError):
                # The server closed the connection: the campaign ended.
                self.closed = True


def test_a_client_watches_a_campaign_live(
    truth: trical.Robot,
    nominal: trical.Robot,
    artifact: trical.Artifact,
    cell_path: Path,
    tmp_path: Path,
) -> None:
    plan = trical.plan(nominal, artifact, cell_path, per_ball=3, pool=800, seed=2)
    port = free_port()
    clients: list[FoxgloveClient] = []

    def progress(done: int, total: int, iteration: int, residual: float) -> None:
        # The server is up before the first call: subscribe then, and keep reading.
        if not clients:
            clients.append(FoxgloveClient(port))
            clients[0].pump(1.0)
        else:
            clients[0].pump(0.02)

    with trical.SimCell(truth, artifact, seed=3, encoder_noise_deg=0.0) as cell:
        run = cell.measure(plan, tmp_path, progress=progress, live=f"127.0.0.1:{port}")
    c = clients[0]
    c.pump(5.0)
    assert run.measured == len(plan)
    assert c.server_info["name"] == "trical"
    assert not COMMANDING & set(c.server_info.get("capabilities", [])), c.server_info
    topics = {ch["topic"]: ch for ch in c.channels.values()}
    for t in ["/indicators", "/joints", "/commands", "/events", "/progress", "/tf", "/scene"]:
        assert t in topics, sorted(topics)
    assert topics["/tf"]["schemaName"] == "foxglove.FrameTransforms"
    assert topics["/tf"]["encoding"] == "protobuf"
    assert topics["/scene"]["schemaName"] == "foxglove.SceneUpdate"
    assert topics["/indicators"]["encoding"] == "json"
    for t in ["/indicators", "/tf", "/progress", "/scene", "/joints"]:
        assert c.messages.get(t), f"no {t} message reached the client"
    r = [json.loads(m)["r_mm"] for m in c.messages["/indicators"]]
    assert all(len(v) == 3 for v in r)
    progress_msgs = [json.loads(m) for m in c.messages["/progress"]]
    last = progress_msgs[-1]
    assert last["total"] == len(plan) and last["done"] == len(plan)
    assert last["left_s"] == pytest.approx(0.0) and last["elapsed_s"] > 0
    # The frames: decoded by Google's protobuf runtime from the advertised schema.
    Tf = protobuf_class("foxglove.FrameTransforms", topics["/tf"]["schema"])
    tf = Tf.FromString(c.messages["/tf"][-1])
    assert [t.child_frame_id for t in tf.transforms] == FRAMES
    assert tf.transforms[0].parent_frame_id == "world"
    Scene = protobuf_class("foxglove.SceneUpdate", topics["/scene"]["schema"])
    ids = {e.id for m in c.messages["/scene"] for e in Scene.FromString(m).entities}
    assert {"robot", "artifact"} <= ids


def read_all(path: Path, truncated: bool = False):
    """(topic, schema, decoded) of every message of an MCAP file, by the official reader:
    protobuf decoded by mcap-protobuf-support, JSON by json. A killed writer's file (no
    summary, no footer) is read record by record: the record cut short, if any, is its
    only loss, and ends the list as ("<end>", None, error)."""
    protobuf = DecoderFactory()
    msgs = []
    with open(path, "rb") as f:
        reader = NonSeekingReader(f) if truncated else make_reader(f)
        # In file order: a time-ordered read would sort the whole file before the first.
        it = reader.iter_messages(log_time_order=False)
        while True:
            try:
                schema, channel, message = next(it)
            except StopIteration:
                break
            except Exception as e:
                if not truncated:
                    raise
                msgs.append(("<end>", None, repr(e)))
                break
            if channel.message_encoding == "json":
                decoded = json.loads(message.data)
            else:
                decoded = protobuf.decoder_for(channel.message_encoding, schema)(message.data)
            msgs.append((channel.topic, schema, decoded))
    return msgs


def test_the_trace_file_has_typed_channels_and_frames_that_compose_to_the_fk(
    truth: trical.Robot,
    nominal: trical.Robot,
    artifact: trical.Artifact,
    cell_path: Path,
    tmp_path: Path,
) -> None:
    plan = trical.plan(nominal, artifact, cell_path, per_ball=3, pool=800, seed=3)
    with trical.SimCell(truth, artifact, seed=4, encoder_noise_deg=0.0) as cell:
        run = cell.measure(plan, tmp_path)
    msgs = read_all(run.mcap)
    kinds = {(t, s.name, s.encoding) for t, s, _ in msgs}
    assert ("/tf", "foxglove.FrameTransforms", "protobuf") in kinds
    assert ("/scene", "foxglove.SceneUpdate", "protobuf") in kinds
    for t in ["indicators", "joints", "commands", "events", "progress"]:
        assert (f"/{t}", t, "jsonschema") in kinds
    # Each recorded row's joints (/joints) follow the frames of those same joints (/tf):
    # the composed TCP is the campaign model's FK of them (the simulated cell plans and
    # checks with the true robot).
    last_tf = None
    checked = 0
    for topic, _s, decoded in msgs:
        if topic == "/tf":
            last_tf = decoded
        elif topic == "/joints":
            q = decoded["q_deg"]
            assert last_tf is not None
            world = compose(last_tf.transforms)
            fk = truth.fk(np.array(q))
            np.testing.assert_allclose(world[:3, 3] * 1000.0, fk[:3, 3], atol=1e-6)
            np.testing.assert_allclose(world[:3, :3], fk[:3, :3], atol=1e-9)
            checked += 1
    assert checked == len(plan) == run.measured
    check_layout(cell_path.parent.parent / "foxglove" / "trical.json", {t for t, _, _ in msgs})


# Foxglove's panel types the shipped layout may use (its built-in panels).
PANELS = {"Plot", "3D", "RawMessages", "Table"}


def check_layout(path: Path, topics: set[str]) -> None:
    """The shipped Foxglove layout: every panel in the mosaic is configured, of a built-in
    type, and reads a topic the trace has (the indicator plots one value each)."""
    layout = json.loads(path.read_text())
    config = layout["configById"]

    def leaves(node):
        if isinstance(node, str):
            yield node
        else:
            yield from leaves(node["first"])
            yield from leaves(node["second"])

    shown = list(leaves(layout["layout"]))
    assert sorted(shown) == sorted(config), "every configured panel is shown, once"
    assert {p.split("!")[0] for p in shown} <= PANELS
    plots = [config[p] for p in shown if p.startswith("Plot!")]
    assert sorted(c["paths"][0]["value"] for c in plots) == [
        f"/indicators.r_mm[{k}]" for k in range(3)
    ]
    for p in shown:
        c = config[p]
        used = [c["topicPath"]] if "topicPath" in c else [x["value"] for x in c.get("paths", [])]
        used += list(c.get("topics", {}))
        for u in used:
            assert u.split(".")[0] in topics, (p, u)


def served_cell_file(cell_path: Path, sim: trical.SimCell, out: Path) -> Path:
    """The thesis cell file pointed at a served simulated cell (controller and ptys)."""
    robots = cell_path.parent.parent / "robots"
    artifacts = cell_path.parent.parent / "artifacts"
    text = (
        cell_path.read_text()
        .replace('driver = "sim"', 'driver = "kukavarproxy"')
        .replace('address = "127.0.0.1:7000"', f'address = "{sim.address}"')
        .replace(
            'ports = ["/dev/ttyUSB0", "/dev/ttyUSB1", "/dev/ttyUSB2"]',
            "ports = " + json.dumps(sim.indicator_ports),
        )
        .replace("../robots/", f"{robots}/")
        .replace("../artifacts/", f"{artifacts}/")
    )
    out.write_text(text)
    return out


def test_a_killed_campaign_leaves_a_readable_trace(
    truth: trical.Robot,
    artifact: trical.Artifact,
    nominal: trical.Robot,
    tmp_path: Path,
    cell_path: Path,
    repo_root: Path,
) -> None:
    """`trical measure` on the real protocols (a served simulated cell, 20x real time),
    killed with SIGKILL after a few poses: the rows synced before the kill are in the
    CSV and their messages in the MCAP, which the official reader reads to the cut."""
    exe = os.environ.get("TRICAL_BIN") or str(repo_root / "target" / "debug" / "trical")
    if not Path(exe).is_file():
        pytest.skip(f"no trical binary at {exe} (cargo build, or set TRICAL_BIN)")
    plan = trical.plan(nominal, artifact, cell_path, per_ball=3, pool=800, seed=4)
    plan_file = tmp_path / "plan.json"
    plan.write(plan_file)
    out = tmp_path / "run"
    csv = out / "measurements.csv"
    home = plan.approach_deg[0]
    with trical.SimCell(truth, artifact, serve=True, time_scale=20.0, home_deg=home) as sim:
        cell = served_cell_file(cell_path, sim, tmp_path / "cell.toml")
        p = subprocess.Popen(
            [exe, "measure", "--cell", str(cell), "--plan", str(plan_file), "--out", str(out), "-q"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
        )
        try:
            deadline = time.monotonic() + 90
            while time.monotonic() < deadline and p.poll() is None:
                if csv.is_file() and csv.read_text().count("\n") >= 6:
                    break
                time.sleep(0.01)
            assert p.poll() is None, p.stderr.read().decode() if p.stderr else ""
            p.send_signal(signal.SIGKILL)
            p.wait(timeout=10)
        finally:
            if p.poll() is None:
                p.kill()
    rows = [l for l in csv.read_text().splitlines() if l and not l.startswith("#")][1:]
    assert 0 < len(rows) < len(plan), len(rows)
    msgs = read_all(out / "session.mcap", truncated=True)
    assert msgs and msgs[0][0] != "<end>"
    joints = [m[2]["q_deg"] for m in msgs if m[0] == "/joints"]
    # Every row synced to the CSV before the kill has its /joints message in the trace
    # (the trace is flushed a moment after the row: the last may be missing), the same
    # joints to the digit.
    assert len(rows) - 1 <= len(joints) <= len(rows), (len(joints), len(rows))
    for row, q in zip(rows, joints):
        cells = row.split(",")
        assert [float(v) for v in cells[2:8]] == q
    assert any(m[0] == "/tf" for m in msgs) and any(m[0] == "/indicators" for m in msgs)
