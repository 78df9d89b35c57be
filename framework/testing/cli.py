"""``python -m framework.testing``: run the conformance suite over the registered components."""

from __future__ import annotations

import argparse
import os

import pytest

from framework.testing import plugin
from framework.testing.plugin import SUITE


def _autoloaded() -> bool:
    """True if pytest loads this plugin by itself (gsph installed, autoload not disabled)."""
    from importlib.metadata import entry_points  # noqa: PLC0415

    if os.environ.get("PYTEST_DISABLE_PLUGIN_AUTOLOAD"):
        return False
    return any(ep.value == "framework.testing" for ep in entry_points(group="pytest11"))


def main(argv: list[str] | None = None) -> int:
    """Run the conformance suite; options other than --kind/--name go to pytest."""
    from framework.components import KINDS  # noqa: PLC0415

    parser = argparse.ArgumentParser(
        prog="python -m framework.testing",
        description="Run gsph's conformance suite over the registered components "
                    "(built-in and installed plugins).",
        epilog="Other options are passed to pytest, e.g. -x, -q, -k positivity.")
    parser.add_argument("--kind", action="append", default=[], choices=KINDS,
                        help="only components of this kind (repeatable)")
    parser.add_argument("--name", action="append", default=[],
                        help="only components with this name, a shell pattern (repeatable)")
    args, rest = parser.parse_known_args(argv)
    pytest_args = [str(SUITE), "-p", "no:cacheprovider"]
    pytest_args += [f"--gsph-kind={k}" for k in args.kind] + [f"--gsph-name={n}" for n in args.name]
    # the plugin as an object: python -m imported it already, and -p would warn that
    # pytest cannot rewrite its asserts
    plugins = [] if _autoloaded() else [plugin]
    return int(pytest.main(pytest_args + rest, plugins=plugins))

