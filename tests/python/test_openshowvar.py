"""A third-party KUKAVARPROXY client (py-openshowvar) against trical's virtual controller.

Why: the virtual controller is what trical's own client is tested against; an independent
client proves it speaks the protocol real tools speak, not just our reading of it.
The controller runs as the `virtual_controller` example (`cargo run --release`).
"""

from __future__ import annotations

import queue
import shutil
import subprocess
import threading
from pathlib import Path
from typing import Iterator

import pytest

py_openshowvar = pytest.importorskip("py_openshowvar")

# The first `cargo run --release` may have to build the example.
START_TIMEOUT_S = 900.0


@pytest.fixture(scope="module")
def controller(repo_root: Path, thesis_path: Path) -> Iterator[tuple[str, int]]:
    if shutil.which("cargo") is None:
        pytest.skip("cargo is not installed")
    proc = subprocess.Popen(
        [
            "cargo", "run", "--release", "-q", "-p", "trical-io",
            "--example", "virtual_controller", "--",
            str(thesis_path), "--port", "0", "--time-scale", "100", "--seconds", "600",
        ],
        cwd=repo_root,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    lines: queue.Queue[str] = queue.Queue()

    def pump() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            lines.put(line)

    threading.Thread(target=pump, daemon=True).start()
    try:
        try:
            line = lines.get(timeout=START_TIMEOUT_S)
        except queue.Empty:
            pytest.fail("the virtual controller did not start")
        assert line.startswith("listening on 127.0.0.1:"), line
        port = int(line.strip().rsplit(":", 1)[1])
        yield "127.0.0.1", port
    finally:
        # Closing stdin is the controller's signal to stop.
        if proc.stdin is not None:
            proc.stdin.close()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)


def test_reads_ov_pro_and_writes_trical_vel(controller: tuple[str, int]) -> None:
    ip, port = controller
    client = py_openshowvar.openshowvar(ip, port)
    try:
        assert client.can_connect
        assert client.read("$OV_PRO", debug=False) == b"100"
        assert client.write("TRICAL_VEL", "42", debug=False) == b"42"
        assert client.read("TRICAL_VEL", debug=False) == b"42"
        assert client.read("PING", debug=False) == b"PONG"
        # The quirk: an unknown variable is an empty value with status ok.
        assert client.read("NO_SUCH_VARIABLE", debug=False) == b""
        axis = client.read("$AXIS_ACT", debug=False)
        assert axis.startswith(b"{E6AXIS: A1 ")
    finally:
        client.close()


def test_a_ptp_through_the_krl_contract(controller: tuple[str, int]) -> None:
    import time

    ip, port = controller
    client = py_openshowvar.openshowvar(ip, port)
    try:
        seq = int(client.read("TRICAL_SEQ", debug=False))
        target = "{E6AXIS: A1 5.0, A2 -85.0, A3 80.0, A4 0.0, A5 40.0, A6 0.0}"
        assert client.write("TRICAL_AXIS", target, debug=False)
        assert client.write("TRICAL_VEL", "100", debug=False) == b"100"
        assert client.write("TRICAL_CMD", "1", debug=False) == b"1"
        assert client.write("TRICAL_SEQ", str(seq + 1), debug=False) == str(seq + 1).encode()
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline:
            if client.read("TRICAL_ACK", debug=False) == str(seq + 1).encode():
                break
            time.sleep(0.01)
        assert client.read("TRICAL_ERR", debug=False) == b"0"
        axis = client.read("$AXIS_ACT", debug=False).decode()
        assert "A1 5.000000" in axis and "A2 -85.000000" in axis
    finally:
        client.close()
