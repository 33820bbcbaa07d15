"""The release wheel (scripts/build-wheel, run by scripts/test) is one abi3 manylinux2014
wheel, installs into a fresh virtual environment and works there; the sdist builds and
installs with pip where cargo exists.

Why: the test venv also has the package installed, with every test dependency beside it;
a wheel that only works because of something else in that venv would pass every other
test. Here a new venv gets nothing but the wheel and what it declares (numpy).
"""

from __future__ import annotations

import json
import os
import platform
import re
import shutil
import subprocess
import sys
import venv
import zipfile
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
    got = json.loads(run.stdout)
    assert Path(got["file"]).resolve().is_relative_to(env_dir.resolve())
    assert got["version"] == trical.__version__
    assert got["typed"] and got["stubs"] and got["n"] == 72
    # The same numbers as the package under test.
    here = trical.Robot.from_toml(model).fk(q)[:3, 3].tolist()
    assert got["xyz"] == pytest.approx(here, abs=1e-12)


LINUX_X86_64 = sys.platform == "linux" and platform.machine() == "x86_64"


@pytest.mark.skipif(not LINUX_X86_64, reason="the manylinux tag is Linux x86_64's")
def test_the_wheel_is_manylinux2014_and_auditwheel_agrees(repo_root: Path) -> None:
    # scripts/build-wheel links against glibc 2.17 with zig: the tag says so, the
    # extension asks for no glibc symbol version above 2.17 (read from its bytes: the
    # version strings of the symbols it imports), and auditwheel, an independent reader
    # of the ELF, finds the wheel consistent with manylinux_2_17.
    wheel = the_wheel(repo_root)
    tags = wheel.name.removesuffix(".whl").split("-")[-1].split(".")
    assert "manylinux_2_17_x86_64" in tags and "manylinux2014_x86_64" in tags, wheel.name
    with zipfile.ZipFile(wheel) as z:
        so = [n for n in z.namelist() if n.endswith(".so")]
        assert len(so) == 1, so
        data = z.read(so[0])
    versions = {tuple(map(int, v.split(b"."))) for v in re.findall(rb"GLIBC_(2\.\d+(?:\.\d+)?)", data)}
    assert versions and max(versions) <= (2, 17), sorted(versions)[-3:]
    show = subprocess.run(
        [sys.executable, "-m", "auditwheel", "show", str(wheel)],
        capture_output=True, text=True, timeout=120,
    )
    assert show.returncode == 0, show.stdout + show.stderr
    said = " ".join(show.stdout.split())
    assert 'consistent with the following platform tag: "manylinux_2_17_x86_64"' in said, said


@pytest.mark.skipif(shutil.which("cargo") is None, reason="an sdist builds where cargo exists")
@pytest.mark.skipif(sys.platform == "win32", reason="venv layout of unix")
def test_the_sdist_builds_and_installs_with_pip(repo_root: Path, tmp_path: Path) -> None:
    # `maturin sdist`, then `pip install trical-<v>.tar.gz` into a fresh venv: the crates
    # compile from the archive alone (the shipped data/ files they embed included). The
    # build shares the repository's target dir and the dev profile, so that it costs the
    # crates' own compile and not the dependencies' again.
    out = tmp_path / "sdist"
    made = subprocess.run(
        [sys.executable, "-m", "maturin", "sdist", "--out", str(out)],
        capture_output=True, text=True, timeout=300, cwd=repo_root,
    )
    assert made.returncode == 0, made.stdout + made.stderr
    (sdist,) = out.glob("trical-*.tar.gz")
    env_dir = tmp_path / "fresh"
    venv.EnvBuilder(with_pip=True, clear=True).create(env_dir)
    py = env_dir / "bin" / "python"
    env = dict(os.environ, CARGO_TARGET_DIR=str(repo_root / "target"),
               MATURIN_PEP517_ARGS="--profile dev")
    # maturin leaves the wheel it builds in <target>/wheels too: keep that folder holding
    # the release wheel alone.
    wheels = repo_root / "target" / "wheels"
    before = set(wheels.glob("*")) if wheels.is_dir() else set()
    try:
        install = subprocess.run(
            [str(py), "-m", "pip", "install", "--quiet", "--disable-pip-version-check",
             str(sdist)],
            capture_output=True, text=True, timeout=1800, env=env, cwd=tmp_path,
        )
    finally:
        for extra in (set(wheels.glob("*")) if wheels.is_dir() else set()) - before:
            extra.unlink()
    assert install.returncode == 0, install.stdout[-4000:] + install.stderr[-4000:]
    model = repo_root / "data" / "robots" / "kr6-r700-sixx-thesis.toml"
    q = [10.0, -80.0, 95.0, 5.0, 40.0, -15.0]
    run = subprocess.run(
        [str(py), "-c", "import json, sys, trical\n"
         f"print(json.dumps(trical.Robot.from_toml({str(model)!r}).fk({q!r})[:3, 3].tolist()))"],
        capture_output=True, text=True, timeout=120, cwd=tmp_path,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    here = trical.Robot.from_toml(model).fk(q)[:3, 3].tolist()
    assert json.loads(run.stdout) == pytest.approx(here, abs=1e-12)
