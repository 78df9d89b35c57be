"""The example problem plugin docs/examples/gsph-twotube, found through its entry point
without installing anything: a .dist-info made from its pyproject.toml in a temporary
directory on PYTHONPATH, then its own tests and `gsph list` in subprocesses."""

import os
import subprocess
import sys
import tomllib

from tests.conftest import ROOT

EXAMPLE = ROOT / "docs" / "examples" / "gsph-twotube"


def discoverable(tmp_path) -> dict:
    """The environment of a process that sees the example as an installed distribution."""
    project = tomllib.loads((EXAMPLE / "pyproject.toml").read_text())["project"]
    info = tmp_path / f"{project['name'].replace('-', '_')}-{project['version']}.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {project['name']}\nVersion: {project['version']}\n")
    lines = "".join(f"{name} = {module}\n" for name, module in project["entry-points"]["gsph"].items())
    (info / "entry_points.txt").write_text(f"[gsph]\n{lines}")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTEST_ADDOPTS",)}
    env["PYTHONPATH"] = os.pathsep.join([str(tmp_path), str(EXAMPLE), str(ROOT)])
    return env


def test_the_example_passes_its_own_tests(tmp_path):
    res = subprocess.run([sys.executable, "-m", "pytest", str(EXAMPLE / "test_gsph_twotube.py"), "-q",
                          "-p", "no:cacheprovider", "--rootdir", str(ROOT)], cwd=tmp_path, env=discoverable(tmp_path),
                         capture_output=True, text=True, timeout=1200)
    assert res.returncode == 0, res.stdout[-4000:] + res.stderr[-2000:]
    assert "5 passed" in res.stdout.splitlines()[-1]


def test_the_example_is_listed_with_its_origin(tmp_path):
    res = subprocess.run([sys.executable, "-m", "framework.cli", "list"], cwd=tmp_path, env=discoverable(tmp_path),
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    line = next(l for l in res.stdout.splitlines() if "two-tube" in l)
    assert "Two shock tubes side by side" in line and line.rstrip().endswith("[gsph-twotube (gsph_twotube)]")
    assert "warning" not in res.stderr


def test_the_plugin_guide_shows_the_example_verbatim():
    codes = (ROOT / "docs" / "plugins.md").read_text()
    for name in ("pyproject.toml", "gsph_twotube.py"):
        assert f"\n{(EXAMPLE / name).read_text()}```" in codes, (
            f"docs/plugins.md must show docs/examples/gsph-twotube/{name} verbatim in one code block")
