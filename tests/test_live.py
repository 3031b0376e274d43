"""The live views: `run --live` (Foxglove's WebSocket protocol, foxglove-sdk) and `run --rerun`.

The client here is written from the protocol's specification (JSON `serverInfo`/`advertise`/
`subscribe`, binary message data: opcode 1, subscription id u32, log time u64, payload), not from
the server's code, and decodes what it receives with the protobuf classes of the log's topics; what
it receives is compared with run.mcap as `read_run` reads it back. The Rerun stream goes to a real
Rerun server (the `rerun` command that rerun-sdk ships) and is read back from the file it saved.
All traffic stays on 127.0.0.1; every wait is bounded.
"""

from __future__ import annotations

import base64
import json
import os
import shutil
import signal
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("foxglove")
wsc = pytest.importorskip("websockets.sync.client")

from uuvtransport.config.schema import load_scenario  # noqa: E402
from uuvtransport.io.live import LiveServer, parse_address  # noqa: E402
from uuvtransport.io.log import TOPICS, _descriptor_set, read_run  # noqa: E402
from uuvtransport.sim.observers import McapRecorder  # noqa: E402
from uuvtransport.sim.simulation import Simulation  # noqa: E402

SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]


class Client:
    """A minimal Foxglove WebSocket client: advertise -> subscribe to every channel -> messages."""

    def __init__(self, url: str) -> None:
        self._connection = wsc.connect(url, subprotocols=SUBPROTOCOLS, open_timeout=10)
        self.ws = self._connection.__enter__()
        self.channels: dict[int, dict] = {}
        deadline = time.monotonic() + 10
        while len(self.channels) < len(TOPICS) and time.monotonic() < deadline:
            m = self.ws.recv(timeout=5)
            if isinstance(m, str):
                msg = json.loads(m)
                if msg["op"] == "advertise":
                    self.channels.update({c["id"]: c for c in msg["channels"]})
        self.by_sub = {}
        subs = []
        for k, (cid, ch) in enumerate(sorted(self.channels.items()), start=1):
            self.by_sub[k] = ch
            subs.append({"id": k, "channelId": cid})
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    def messages(self, until: float, stop_after: dict[str, int] | None = None) -> dict[str, list]:
        """Decoded messages by topic, received until `until` (monotonic s), the socket closes, or
        `stop_after` counts are reached."""
        got: dict[str, list] = {}
        while time.monotonic() < until:
            try:
                m = self.ws.recv(timeout=max(0.05, until - time.monotonic()))
            except TimeoutError:
                break
            except Exception:  # noqa: BLE001 - the server stopped at the end of the run
                break
            if isinstance(m, bytes) and m[0] == 1:
                _, sub, ns = struct.unpack_from("<BIQ", m)
                topic = self.by_sub[sub]["topic"]
                got.setdefault(topic, []).append((ns, TOPICS[topic].FromString(m[13:])))
            if stop_after and all(len(got.get(t, ())) >= n for t, n in stop_after.items()):
                break
        return got

    def close(self) -> None:
        self._connection.__exit__(None, None, None)


def test_parse_address_defaults_to_loopback():
    assert parse_address("8765") == ("127.0.0.1", 8765)
    assert parse_address("0.0.0.0:9000") == ("0.0.0.0", 9000)
    assert parse_address("[::1]:9000") == ("::1", 9000)
    for bad in ("", "host:", "99999", "a:b"):
        with pytest.raises(ValueError, match="PORT"):
            parse_address(bad)


def test_a_client_receives_the_channels_during_a_run(tmp_path):
    sc = load_scenario("single_lift", overrides={"duration_s": 2.0})
    server = LiveServer.start("127.0.0.1", 0)
    try:
        sim = Simulation(sc, observers=[McapRecorder(tmp_path, live=server)], trace=False)
        sim.reset()
        client = Client(server.address)
        # the schemas advertised are the log's own (the same FileDescriptorSet bytes)
        adv = {c["topic"]: c for c in client.channels.values()}
        assert set(adv) == set(TOPICS)
        for topic, cls in TOPICS.items():
            assert (
                adv[topic]["encoding"] == "protobuf" and adv[topic]["schemaName"] == cls.DESCRIPTOR.full_name
            )
            assert base64.b64decode(adv[topic]["schema"]) == _descriptor_set(cls.DESCRIPTOR.file)
        # the scene's shapes, sent at t = 0 before anyone subscribed, come again on subscribing
        first = client.messages(time.monotonic() + 10, stop_after={"/uuvtransport/scene": 1})
        assert first["/uuvtransport/scene"][0][1].entities[0].id == "uuv_1"
        time.sleep(0.3)  # the other subscriptions of the same request are in place
        while not sim.done:
            sim.step()
        got = client.messages(time.monotonic() + 3)
        client.close()
    finally:
        server.close()
    rec = read_run(tmp_path / "run.mcap")
    for topic in ("/tf", "/uuvtransport/state", "/uuvtransport/cables", "/uuvtransport/formation"):
        assert topic in got, topic
    # every logged tick after the subscription arrived, with the file's values
    st = got["/uuvtransport/state"]
    t_live = np.array([m.t for _, m in st])
    np.testing.assert_array_equal(t_live, rec.t[rec.t > 0])
    assert [ns for ns, _ in st] == [round(t * 1e9) for t in t_live]
    tension = np.array([list(m.tension) for _, m in got["/uuvtransport/cables"]])
    np.testing.assert_array_equal(tension, rec.tension[rec.t > 0])
    err = np.array([list(m.error) for _, m in got["/uuvtransport/formation"]])
    np.testing.assert_array_equal(err, rec.error[rec.t > 0])
    events = [m.message for _, m in got["/uuvtransport/events"]]
    assert any(e.startswith("run ended: timeout") for e in events)


def _cli_env() -> dict[str, str]:
    return {**os.environ, "PYTHONUNBUFFERED": "1"}


def test_run_live_from_the_command_line_serves_on_loopback(tmp_path):
    """`uuvtransport run --live 0` (a free port, host by default): a client receives while it runs."""
    exe = [sys.executable, "-m", "uuvtransport.cli"]
    proc = subprocess.Popen(
        [*exe, "run", "--duration", "400", "--out", str(tmp_path), "--live", "0"],
        stderr=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        text=True,
        env=_cli_env(),
    )
    try:
        url = None
        deadline = time.monotonic() + 120
        while url is None and time.monotonic() < deadline:
            line = proc.stderr.readline()
            if not line:
                break
            if "live view on " in line:
                url = line.split("live view on ")[1].split()[0]
        assert url is not None and url.startswith("ws://127.0.0.1:"), url
        port = int(url.rsplit(":", 1)[1])
        import psutil

        listening = [
            c.laddr for c in psutil.net_connections("tcp") if c.status == "LISTEN" and c.laddr.port == port
        ]
        assert listening and all(a.ip == "127.0.0.1" for a in listening), listening
        client = Client(url)
        # the scene's setup is sent as the client subscribes to it, in no set order with the state's
        # first messages: wait for both (on a loaded machine the 20 states came first)
        got = client.messages(
            time.monotonic() + 60, stop_after={"/uuvtransport/state": 20, "/uuvtransport/scene": 1}
        )
        client.close()
    finally:
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=60)
    t = [m.t for _, m in got["/uuvtransport/state"]]
    assert len(t) >= 20 and all(b > a for a, b in zip(t, t[1:], strict=False))
    assert "/uuvtransport/scene" in got  # the kept scene setup, then the cables
    # ended by the SIGINT above (130), or done before it came (0): its files whole either way
    status = json.loads((tmp_path / "summary.json").read_text())["status"]
    assert (proc.returncode, status) in ((130, "interrupted"), (0, "timeout"), (0, "reached_goal"))


def test_a_port_that_cannot_be_bound_costs_one_warning_line(cli, tmp_path):
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        r = cli("run", "--duration", "0.5", "--out", tmp_path, "--live", f"127.0.0.1:{port}")
    assert r.code == 0
    warn = [line for line in r.err_lines if "warning" in line]
    assert len(warn) == 1 and f"127.0.0.1:{port}" in warn[0] and "the run goes on" in warn[0]
    assert json.loads((tmp_path / "summary.json").read_text())["status"] == "timeout"


def test_bad_live_address_is_bad_input(cli, tmp_path):
    r = cli("run", "--duration", "0.5", "--out", tmp_path / "x", "--live", "host:port")
    assert r.code == 2 and len(r.err_lines) == 1 and "--live" in r.err
    assert not (tmp_path / "x").exists()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _rerun_cli() -> str | None:
    here = Path(sys.executable).parent / "rerun"
    return str(here) if here.exists() else shutil.which("rerun")


@pytest.mark.filterwarnings("ignore:RRD file has no footer")
def test_rerun_stream_reaches_a_running_rerun_server(cli, tmp_path):
    exe = _rerun_cli()
    if exe is None:
        pytest.skip("the rerun CLI (shipped with rerun-sdk) is not installed")
    from rerun.chunk import RrdReader

    port = _free_port()
    rrd = tmp_path / "live.rrd"
    server = subprocess.Popen(
        [exe, "--port", str(port), "--save", str(rrd)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=0.5).close()
                break
            except OSError:
                time.sleep(0.2)
        r = cli("run", "--duration", "2", "--out", tmp_path / "run", "--rerun-url", f"127.0.0.1:{port}")
        assert r.code == 0 and "warning" not in r.err, r.err
        # the server writes what it receives as it comes: wait until the file stops growing
        size, stable = -1, 0
        while stable < 3 and time.monotonic() < deadline:
            now = rrd.stat().st_size if rrd.exists() else 0
            stable = stable + 1 if now == size and now > 0 else 0
            size = now
            time.sleep(0.3)
    finally:
        server.send_signal(signal.SIGINT)
        try:  # what it received is on disk (the file stopped growing): it need not be waited for long
            server.wait(timeout=5)
        except subprocess.TimeoutExpired:
            server.kill()
            server.wait(timeout=30)
    rows: dict[str, int] = {}
    for chunk in RrdReader(rrd).stream().collect().stream():
        rows[chunk.entity_path] = rows.get(chunk.entity_path, 0) + chunk.num_rows
    T = len(read_run(tmp_path / "run" / "run.mcap").t)
    for i in range(1, 5):
        assert f"/world/uuv_{i}/hull" in rows
        assert rows[f"/world/uuv_{i}"] >= T  # a pose per logged tick (and the final one)
    assert rows["/world/cables"] >= T and "/plots/edge_error/e_1P" in rows and "/events" in rows


def test_no_rerun_viewer_costs_one_warning_line(cli, tmp_path):
    port = _free_port()  # nothing listens there
    r = cli("run", "--duration", "0.5", "--out", tmp_path, "--rerun-url", f"127.0.0.1:{port}")
    assert r.code == 0
    warn = [line for line in r.err_lines if "warning" in line]
    assert len(warn) == 1 and "no Rerun viewer" in warn[0]
