"""Every code block in docs/*.md runs, by the rules stated at the top of docs/index.md:

- ``python``: executed; the blocks of one file run in order in one namespace;
- ``bash`` / ``sh`` / ``shell``: executed with ``bash -euo pipefail`` (the venv's ``gsph``
  and ``python`` first on PATH);
- ``toml``: parsed; with a ``[problem]`` table validated as a run (RunConfig), with a
  ``[study]`` table as a study (StudyConfig);
- ``json``: parsed;
- ``text`` or no language: output listings, not run;
- ``<language> no-run: <reason>``: not run (the reason is required); keep these few.

All blocks of one file share a fresh temporary working directory holding copies of the
repository's ``problems/*.toml`` and ``studies/*.toml``, so ``gsph run problems/sod.toml``
works and nothing is written into the tree. The reports in docs/reports/ are dated records:
their blocks are not run.

README.md and every page under docs/, reports included, are also read for their links
(every relative link names an existing file) and for citations the reader cannot follow
(issue numbers, design notes such as DESIGN.md).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import tomllib
import traceback
import types
from dataclasses import dataclass
from pathlib import Path

import pytest

from tests.conftest import ROOT

DOCS = ROOT / "docs"
RUN = {"python": "python", "bash": "bash", "sh": "bash", "shell": "bash", "toml": "toml", "json": "json"}
OUTPUT = {"", "text"}
FENCE = re.compile(r"^(?P<indent>\s*)(?P<fence>`{3,}|~{3,})\s*(?P<info>[^`]*?)\s*$")
#: the no-run blocks are an exception: more than this many is a sign the docs drift from the code
MAX_NO_RUN = 12


@dataclass
class Block:
    path: Path
    line: int  # 1-based line of the opening fence
    language: str
    no_run: str | None  # the reason, or None when the block runs
    code: str

    @property
    def where(self) -> str:
        return f"{self.path.name}:{self.line}"


def code_blocks(path: Path) -> list[Block]:
    """Fenced code blocks of a Markdown file (``` or ~~~, any indentation)."""
    blocks, lines = [], path.read_text().splitlines()
    i = 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        fence, indent, info = m["fence"], len(m["indent"]), m["info"]
        start, body = i + 1, []
        i += 1
        while i < len(lines):
            close = FENCE.match(lines[i])
            if close and close["fence"][0] == fence[0] and len(close["fence"]) >= len(fence) and not close["info"]:
                break
            line = lines[i]
            body.append(line[indent:] if line[:indent].strip() == "" else line.lstrip())
            i += 1
        else:
            raise AssertionError(f"{path.name}:{start}: code block never closed")
        i += 1
        language, _, flags = info.partition(" ")
        no_run = None
        flags = flags.strip()
        if flags.startswith("no-run"):
            no_run = flags.removeprefix("no-run").lstrip(":").strip()
        elif flags:
            raise AssertionError(f"{path.name}:{start}: unknown flag {flags!r} after the language "
                                 "(the only one is 'no-run: <reason>')")
        blocks.append(Block(path, start, language.lower(), no_run, "\n".join(body) + "\n"))
    return blocks


def prepare_workdir(path: Path) -> Path:
    """A directory with copies of the repository's run and study configurations."""
    for folder in ("problems", "studies"):
        (path / folder).mkdir(parents=True, exist_ok=True)
        for toml in (ROOT / folder).glob("*.toml"):
            shutil.copy(toml, path / folder / toml.name)
    return path


def run_block(block: Block, namespace: dict, workdir: Path) -> None:
    """Run one block; a failure names the file and line of the block."""
    kind = RUN.get(block.language)
    if block.no_run is not None or block.language in OUTPUT:
        return
    if kind is None:
        raise AssertionError(f"{block.where}: code blocks in language {block.language!r} cannot run; use "
                             f"one of {', '.join(sorted(RUN))}, 'text' for output, or mark it "
                             f"'{block.language} no-run: <reason>'")
    if kind == "python":
        # a real file, so that numba.njit(cache=True) and inspect.getsource work in the block
        source = workdir / "_doc_blocks" / f"{block.path.stem}_{block.line}.py"
        source.parent.mkdir(exist_ok=True)
        source.write_text(block.code)
        cwd = os.getcwd()
        os.chdir(workdir)
        try:
            exec(compile(block.code, str(source), "exec"), namespace)  # noqa: S102
        except BaseException as exc:
            lines = [f.lineno for f in traceback.extract_tb(exc.__traceback__) if f.filename == str(source)]
            at = f" (line {block.line + lines[-1]})" if lines else ""
            raise AssertionError(f"{block.where}: python block failed{at}: {type(exc).__name__}: {exc}") from exc
        finally:
            os.chdir(cwd)
    elif kind == "bash":
        bin_dir = str(Path(sys.executable).parent)
        env = {**os.environ, "PATH": f"{bin_dir}{os.pathsep}{os.environ.get('PATH', '')}", "MPLBACKEND": "Agg"}
        res = subprocess.run(["bash", "-euo", "pipefail", "-c", block.code], cwd=workdir, env=env,
                             capture_output=True, text=True, timeout=900)
        if res.returncode != 0:
            raise AssertionError(f"{block.where}: bash block exited with {res.returncode}\n--- block:\n{block.code}"
                                 f"--- stdout:\n{res.stdout[-3000:]}\n--- stderr:\n{res.stderr[-3000:]}")
    elif kind == "toml":
        try:
            data = tomllib.loads(block.code)
        except tomllib.TOMLDecodeError as exc:
            raise AssertionError(f"{block.where}: invalid TOML: {exc}") from None
        check_toml(block, data)
    elif kind == "json":
        try:
            json.loads(block.code)
        except json.JSONDecodeError as exc:
            raise AssertionError(f"{block.where}: invalid JSON: {exc}") from None


def check_toml(block: Block, data: dict) -> None:
    from framework.config import ConfigError, RunConfig

    try:
        if "study" in data:
            from framework.study import StudyConfig

            StudyConfig.load(data)
        elif "problem" in data:
            RunConfig.load(data)
    except (ConfigError, ValueError) as exc:
        raise AssertionError(f"{block.where}: the configuration does not validate: {exc}") from None


def run_file(path: Path, workdir: Path) -> int:
    """Run every block of ``path`` in order; returns how many ran.

    The python blocks share one namespace, a module registered in ``sys.modules`` while
    the file runs, so that functions defined in a block are module-level functions (as
    framework.codegen requires of the numba functions it binds).
    """
    name = "gsph_docs_" + re.sub(r"\W", "_", path.stem)
    module = types.ModuleType(name)
    sys.modules[name] = module
    ran = 0
    prepare_workdir(workdir)
    try:
        for block in code_blocks(path):
            run_block(block, module.__dict__, workdir)
            ran += block.no_run is None and block.language not in OUTPUT
    finally:
        sys.modules.pop(name, None)
    return ran


DOC_FILES = sorted(DOCS.glob("*.md"))
#: every page a reader reaches: the README, the reference pages and the reports
PAGES = [ROOT / "README.md", *sorted(DOCS.rglob("*.md"))]
#: inline links and images, [text](target) and ![alt](target); the target up to a space or ")"
LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
#: citations a reader of the docs cannot follow
UNFOLLOWABLE = re.compile(r"\bissues?\s*#?\d+|(?<![\w&/#])#\d+\b|\bthe issue\b"
                          r"|\b(?:DESIGN|STYLE)\.md\b|\.\./shared\b", re.IGNORECASE)


def page_id(path: Path) -> str:
    return str(path.relative_to(ROOT))


def prose(path: Path) -> list[tuple[int, str]]:
    """(line number, text) of the lines of a Markdown file outside its fenced code blocks."""
    fenced = {n for b in code_blocks(path) for n in range(b.line, b.line + b.code.count("\n") + 2)}
    return [(n, line) for n, line in enumerate(path.read_text().splitlines(), 1) if n not in fenced]


def relative_links(path: Path) -> list[tuple[int, str]]:
    """(line number, target) of each link of ``path`` to a file of the repository."""
    links = []
    for number, line in prose(path):
        for target in LINK.findall(re.sub(r"`[^`]*`", "", line)):
            if re.match(r"[a-z][a-z0-9+.-]*:", target, re.IGNORECASE) or target.startswith("#"):
                continue  # an address (https:, mailto:) or an anchor on the same page
            links.append((number, target))
    return links


@pytest.mark.parametrize("path", DOC_FILES, ids=[p.name for p in DOC_FILES])
def test_code_blocks_run(path, tmp_path):
    run_file(path, tmp_path)


def test_no_run_blocks_are_few_and_justified():
    skipped = [b for p in DOC_FILES for b in code_blocks(p) if b.no_run is not None]
    for b in skipped:
        assert b.no_run, f"{b.where}: a no-run block needs a reason: '{b.language} no-run: <reason>'"
    assert len(skipped) <= MAX_NO_RUN, [b.where for b in skipped]


@pytest.mark.parametrize("path", PAGES, ids=[page_id(p) for p in PAGES])
def test_relative_links_resolve(path):
    broken = [f"{page_id(path)}:{number}: {target}" for number, target in relative_links(path)
              if not (path.parent / target.split("#", 1)[0]).exists()]
    assert not broken, "links to files that do not exist:\n" + "\n".join(broken)


@pytest.mark.parametrize("path", PAGES, ids=[page_id(p) for p in PAGES])
def test_no_issue_numbers_or_design_notes(path):
    found = [f"{page_id(path)}:{number}: {m.group(0)!r} in {line.strip()!r}"
             for number, line in enumerate(path.read_text().splitlines(), 1)
             for m in UNFOLLOWABLE.finditer(line)]
    assert not found, "say the fact itself instead of citing:\n" + "\n".join(found)


def test_link_and_citation_checks_on_a_sample(tmp_path):
    (tmp_path / "there.md").write_text("x\n")
    doc = tmp_path / "page.md"
    doc.write_text("[ok](there.md#a) [gone](missing.md) ![img](there.md) [web](https://example.org) [a](#x)\n"
                   "`[not](a-link.md)`\n```text\n[in a block](no.md) issue 7\n```\nsee issue 4, #12 and DESIGN.md\n")
    assert relative_links(doc) == [(1, "there.md#a"), (1, "missing.md"), (1, "there.md")]
    hits = [m.group(0) for m in UNFOLLOWABLE.finditer(doc.read_text())]
    assert hits == ["issue 7", "issue 4", "#12", "DESIGN.md"]
    assert not UNFOLLOWABLE.findall("## Heading\n# 1D shock\ncolour #1f77b4, a known issues list, page.md#2d")


def test_the_index_states_the_rules():
    text = (DOCS / "index.md").read_text()
    for phrase in ("no-run:", "[problem]", "[study]", "text"):
        assert phrase in text, phrase


SAMPLE = """# sample

```python
x = 21
```

Some text.

   ```python
   y = x * 2
   ```

```toml
[problem]
name = "sod"
n_particles = 100
```

```bash no-run: would take an hour
gsph compare everything.toml
```

````text
```python
this is output, not code
```
````

```bash
test -f problems/sod.toml
echo ok > out.txt
```
"""


def test_runner_on_a_sample(tmp_path):
    doc = tmp_path / "sample.md"
    doc.write_text(SAMPLE)
    blocks = code_blocks(doc)
    assert [(b.language, b.no_run) for b in blocks] == [
        ("python", None), ("python", None), ("toml", None), ("bash", "would take an hour"), ("text", None),
        ("bash", None)]
    assert blocks[1].code == "y = x * 2\n" and blocks[4].code.startswith("```python")
    work = tmp_path / "work"
    work.mkdir()
    assert run_file(doc, work) == 4
    assert (work / "out.txt").read_text() == "ok\n"


@pytest.mark.parametrize("body, message", [
    ("```python\nx = 1\nraise ValueError('boom')\n```\n", "bad.md:1: python block failed (line 3): ValueError: boom"),
    ("text\n\n```bash\nfalse\n```\n", "bad.md:3: bash block exited with 1"),
    ("```toml\n[problem]\nname = \"sod\"\nn_particle = 3\n```\n", "bad.md:1: the configuration does not validate"),
    ("```toml\n[run\n```\n", "bad.md:1: invalid TOML"),
    ("```c\nint main;\n```\n", "bad.md:1: code blocks in language 'c' cannot run"),
    ("```bash later\nls\n```\n", "bad.md:1: unknown flag 'later'"),
])
def test_runner_reports_failures_with_file_and_line(tmp_path, body, message):
    doc = tmp_path / "bad.md"
    doc.write_text(body)
    work = tmp_path / "work"
    work.mkdir()
    with pytest.raises(AssertionError) as err:
        run_file(doc, work)
    assert message in str(err.value)


def test_user_guide_reference_is_generated_from_the_code():
    """The config, CLI and output references in docs/user-guide.md equal what the code generates."""
    from framework import reference

    stale = reference.stale((DOCS / "user-guide.md").read_text())
    assert not stale, (f"docs/user-guide.md: generated sections {stale} are out of date; run "
                       "python -m framework.reference --write docs/user-guide.md")


def test_reference_update_replaces_only_the_regions():
    from framework import reference

    text = ("intro\n" + reference.BEGIN.format(name="cli") + "\nold\n" + reference.END.format(name="cli") + "\nend\n")
    new = reference.update(text, {"cli": "new\n"})
    assert new == text.replace("old", "new")
    assert reference.stale(text, {"cli": "new\n"}) == ["cli"] and reference.stale(new, {"cli": "new\n"}) == []
    with pytest.raises(ValueError, match="no region"):
        reference.update("no markers\n", {"cli": "x\n"})


def test_plugin_walkthrough_shows_the_example_package_verbatim():
    codes = [b.code for b in code_blocks(DOCS / "plugins.md")]
    package = DOCS / "examples" / "gsph-lucy"
    for name in ("pyproject.toml", "gsph_lucy.py"):
        assert (package / name).read_text() in codes, (
            f"docs/plugins.md must show docs/examples/gsph-lucy/{name} verbatim in one code block")
