"""A third-party KUKAVARPROXY client (py-openshowvar) against trical's virtual controller.

Why: the virtual controller is what trical's own client is tested against; an independent
client proves it speaks the protocol real tools speak, not just our reading of it.
The controller is the one `trical.SimCell(serve=True)` runs for a script (the same cell
`trical sim serve` serves), on 127.0.0.1.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any, Iterator

import numpy as np
import pytest

import trical

py_openshowvar = pytest.importorskip("py_openshowvar")

pytestmark = pytest.mark.skipif(
    sys.platform == "win32", reason="the served cell needs unix pseudo-terminals"
)


@pytest.fixture(scope="module")
def served(thesis_path: Path, artifact_path: Path) -> Iterator[trical.SimCell]:
    truth = trical.Robot.from_toml(thesis_path)
    art = trical.Artifact.from_toml(artifact_path)
    with trical.SimCell(truth, art, serve=True, time_scale=100.0) as cell:
        yield cell
    assert not cell.is_open


@pytest.fixture(scope="module")
def controller(served: trical.SimCell) -> tuple[str, int]:
    assert served.address is not None
    host, port = served.address.rsplit(":", 1)
    return host, int(port)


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


def ptp(client: Any, target: str) -> None:
    """One PTP move through the KRL contract (TRICAL_AXIS, _VEL, _CMD, _SEQ, then wait
    for TRICAL_ACK), asserting that the controller reports no error."""
    import time

    seq = int(client.read("TRICAL_SEQ", debug=False))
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


def test_a_ptp_through_the_krl_contract(controller: tuple[str, int]) -> None:
    ip, port = controller
    client = py_openshowvar.openshowvar(ip, port)
    try:
        ptp(client, "{E6AXIS: A1 5.0, A2 -85.0, A3 80.0, A4 0.0, A5 40.0, A6 0.0}")
        axis = client.read("$AXIS_ACT", debug=False).decode()
        # The controller reports the arm where its encoders see it: at the target within
        # the simulated repeatability (σ 1e-3° per joint), so within the campaign's
        # readback tolerance of 0.01° (docs/formats.md, [robot] readback_tolerance_deg).
        fields = dict(f.strip().split(" ") for f in axis.strip("{}").split(":", 1)[1].split(","))
        for k, want in {"A1": 5.0, "A2": -85.0, "A3": 80.0, "A4": 0.0, "A5": 40.0, "A6": 0.0}.items():
            assert abs(float(fields[k]) - want) < 0.01, (k, axis)
    finally:
        client.close()


def test_the_served_arm_stands_where_the_controller_says(
    served: trical.SimCell, controller: tuple[str, int]
) -> None:
    """$AXIS_ACT read by the outside client, put through the true robot's FK (numpy side),
    is the cell's actual TCP to the arm's repeatability: the served controller and
    SimCell.actual_tcp describe the same arm."""
    import re

    ip, port = controller
    client = py_openshowvar.openshowvar(ip, port)
    try:
        # A move of its own (under pytest-xdist the other tests' moves may run in
        # another process, on another cell): the arm then stands off the command.
        ptp(client, "{E6AXIS: A1 -5.0, A2 -80.0, A3 75.0, A4 10.0, A5 35.0, A6 5.0}")
        axis = client.read("$AXIS_ACT", debug=False).decode()
    finally:
        client.close()
    q = [float(re.search(rf"A{k} (-?[0-9.]+)", axis).group(1)) for k in range(1, 7)]  # type: ignore[union-attr]
    tcp = served.truth.fk(q)
    # The controller reports the joints it was commanded to; the arm stands within its
    # repeatability (σ 1e-3° per joint and move, < 0.05 mm at this reach) of them.
    gap = np.linalg.norm(served.actual_tcp()[:3, 3] - tcp[:3, 3])
    assert 0 < gap < 0.05
