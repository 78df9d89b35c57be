"""`gsph compare | report | plot`: one real console run, the rest through ``cli.main``."""

from __future__ import annotations

import textwrap

import numpy as np
import pytest

from framework import study
from framework.cli import main

TINY = """
[study]
name = "tiny"
grid = 64

[base.problem]
name = "sod"
preset = "standard"
n_particles = 40

[base.method]
name = "av-sph"

[base.run]
snapshots = 1
t_end = 0.05

[matrix]
"problem.n_particles" = [40, 60]
"""


def _write(tmp_path, text=TINY, name="tiny.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


@pytest.fixture(scope="module")
def compared(tmp_path_factory):
    from conftest import run_gsph

    tmp = tmp_path_factory.mktemp("cli")
    cfg = _write(tmp)
    out, png = tmp / "tiny.nc", tmp / "tiny.png"
    res = run_gsph("compare", str(cfg), "-o", str(out), "--png", str(png))
    return res, out, png, tmp


def test_compare_writes_the_dataset_prints_the_table_and_draws(compared):
    res, out, png, _ = compared
    assert res.returncode == 0, res.stderr
    header = res.stdout.splitlines()[0].split()
    for column in ("method", "solver", "N", "L1", "rho", "v", "p", "wall", "particle-steps/s", "status"):
        assert column in header
    assert "completed: 2 of 2 variants completed" in res.stdout
    assert "x over the serial sum" in res.stdout.splitlines()[-2]  # the study's speed-up
    ds = study.load(out)
    assert list(ds["problem_n_particles"].values) == [40, 60]
    assert list(ds["status"].values) == ["completed", "completed"]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_report_prints_the_table_as_text_and_markdown(compared, capsys):
    _, out, _, tmp = compared
    assert main(["report", str(out)]) == 0
    text = capsys.readouterr().out
    rows = [line.split() for line in text.splitlines()[1:3]]
    assert [r[:3] for r in rows] == [["av-sph", "none", "40"], ["av-sph", "none", "60"]]
    ds = study.load(out)
    assert f"{ds['L1_density_weighted'].values[0]:.3e}" in text
    assert {"loop", "pareto"} <= set(text.splitlines()[0].split())
    assert main(["report", str(out), "--markdown", "--norm", "Linf"]) == 0
    assert capsys.readouterr().out.startswith("| method | solver | N | Linf rho | Linf v | Linf p |")


def test_plot_writes_a_png_beside_the_results(compared, capsys):
    _, out, _, tmp = compared
    assert main(["plot", str(out), "--field", "velocity"]) == 0
    assert out.with_suffix(".png").read_bytes()[:4] == b"\x89PNG"
    assert capsys.readouterr().out == f"figure -> {out.with_suffix('.png')}\n"


@pytest.mark.parametrize("args, match", [
    (["compare", "{dir}/missing.toml"], "config file not found"),
    (["compare", "{study}", "--workers", "0"], "expected a positive integer"),
    (["compare", "{study}", "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "not allowed with argument"),
    (["compare", "{study}", "-o", "{dir}/no/such/dir/out.nc"], "output directory does not exist"),
    (["compare", "{study}", "--set", "matrix.method=[\"av-sph\", \"nope\"]"], "unknown method 'nope'"),
    (["compare", "{bad}"], "applies to no variant"),
    (["compare", "{study}", "--set", "matrix.solver=[\"hllc\"]"], "must start with one of problem"),
    (["compare", "{study}", "--set", "study.gird=3"], "study.gird: unknown key"),
    (["report", "{dir}/missing.nc"], "study output not found"),
    (["report", "{run}"], "is not a study output"),
    (["plot", "{dir}/missing.nc"], "study output not found"),
])
def test_bad_input_is_one_line_exit_2_and_nothing_written(tmp_path, capsys, args, match):
    import xarray as xr

    cfg = _write(tmp_path)
    bad = _write(tmp_path, TINY.replace('"problem.n_particles"', '"method.alfa"'), "bad.toml")
    run_nc = tmp_path / "run.nc"
    xr.Dataset({"density": ("particle", np.ones(3))}).to_netcdf(run_nc)
    before = set(tmp_path.rglob("*"))
    argv = [a.format(dir=tmp_path, study=cfg, bad=bad, run=run_nc) for a in args]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert match in err
    assert len(err.strip().splitlines()) == 1 and err.startswith("error: ")
    assert set(tmp_path.rglob("*")) == before  # nothing written
