"""The release wheel (`maturin build --release`, built by scripts/test) installs into a
fresh virtual environment and works there.

Why: the test venv also has the package installed, with every test dependency beside it;
a wheel that only works because of something else in that venv would pass every other
test. Here a new venv gets nothing but the wheel and what it declares (numpy).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import venv
from pathlib import Path

import pytest

import trical


def the_wheel(repo_root: Path) -> Path:
    env = os.environ.get("TRICAL_WHEEL")
    if env:
        return Path(env)
    found = sorted((repo_root / "target" / "wheels").glob("trical-*.whl"))
    if len(found) != 1:
        pytest.fail(
            "no single wheel in target/wheels: build it with "
            "`.venv/bin/maturin build --release --out target/wheels` (scripts/test does)"
        )
    return found[0]


def test_one_abi3_wheel_for_cpython_3_9_and_later(repo_root: Path) -> None:
    wheel = the_wheel(repo_root)
    # name-version-python-abi-platform.whl (PEP 427)
    m = re.fullmatch(r"trical-([^-]+)-(cp39)-(abi3)-([^-]+)\.whl", wheel.name)
    assert m, wheel.name
    assert m.group(1) == trical.__version__


@pytest.mark.skipif(sys.platform == "win32", reason="venv layout of unix")
def test_the_wheel_works_in_a_fresh_venv(repo_root: Path, tmp_path: Path) -> None:
    wheel = the_wheel(repo_root)
    env_dir = tmp_path / "fresh"
    venv.EnvBuilder(with_pip=True, clear=True).create(env_dir)
    py = env_dir / "bin" / "python"
    install = subprocess.run(
        [str(py), "-m", "pip", "install", "--quiet", "--disable-pip-version-check", str(wheel)],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert install.returncode == 0, install.stdout + install.stderr
    model = repo_root / "data" / "robots" / "kr6-r700-sixx-thesis.toml"
    q = [10.0, -80.0, 95.0, 5.0, 40.0, -15.0]
    script = (
        "import json, sys, trical\n"
        f"r = trical.Robot.from_toml({str(model)!r})\n"
        f"t = r.fk({q!r})\n"
        "from pathlib import Path\n"
        "pkg = Path(trical.__file__).parent\n"
        "print(json.dumps({'file': trical.__file__, 'version': trical.__version__,\n"
        "  'xyz': t[:3, 3].tolist(), 'typed': (pkg / 'py.typed').is_file(),\n"
        "  'stubs': (pkg / '_trical.pyi').is_file(), 'n': len(trical.PARAMETER_NAMES)}))\n"
    )
    run = subprocess.run(
        [str(py), "-c", script], capture_output=True, text=True, timeout=120, cwd=tmp_path
    )
    assert run.returncode == 0, run.stdout + run.stderr
    import json

    got = json.loads(run.stdout)
    assert Path(got["file"]).resolve().is_relative_to(env_dir.resolve())
    assert got["version"] == trical.__version__
    assert got["typed"] and got["stubs"] and got["n"] == 72
    # The same numbers as the package under test.
    here = trical.Robot.from_toml(model).fk(q)[:3, 3].tolist()
    assert got["xyz"] == pytest.approx(here, abs=1e-12)
