"""The command line: listing, bad input (exit 2, one line, nothing written)."""

from __future__ import annotations

import subprocess
import sys

import pytest


def sph_slm(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "scenarios", *args], capture_output=True, text=True, cwd=cwd, check=False,
                          timeout=300)


def test_list_names_every_builtin_scenario():
    result = sph_slm("list")
    assert result.returncode == 0, result.stderr
    assert "stefan" in result.stdout and "quick" in result.stdout


@pytest.mark.parametrize(
    "args, named",
    [
        (["run", "no-such-scenario"], "no-such-scenario"),
        (["run", "stefan", "--set", "numerics.dxx=0.1"], "numerics.dxx"),
        (["run", "stefan", "--set", "numerics.dx=fast"], "numerics.dx"),
        (["run", "stefan", "--set", "numerics.dx=-0.01"], "numerics.dx"),
        (["run", "stefan", "--set", "numerics.dx=nan"], "numerics.dx"),
        (["run", "stefan", "--set", "material.latent_profile=\"cubic\""], "material.latent_profile"),
        (["run", "stefan", "--preset", "fastest"], "fastest"),
        (["run", "stefan", "--device", "tpu"], "tpu"),
        (["run", "stefan", "--set", "numerics.dx=0.03"], "numerics.dx"),
        (["run", "missing.toml"], "missing.toml"),
        (["run", "stefan", "--bogus"], "--bogus"),
    ],
)
def test_bad_input_exits_2_with_one_line(tmp_path, args, named):
    out = tmp_path / "out"
    result = sph_slm(*args, "--out", str(out))
    assert result.returncode == 2, (result.stdout, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert named in lines[0]
    assert "Traceback" not in result.stderr
    assert not out.exists()


def test_unknown_key_suggests_the_nearest(tmp_path):
    result = sph_slm("run", "stefan", "--set", "numerics.end_tme=1", "--out", str(tmp_path / "o"))
    assert result.returncode == 2 and "did you mean numerics.end_time" in result.stderr


def test_existing_folder_needs_force(tmp_path):
    out = tmp_path / "busy"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    result = sph_slm("run", "stefan", "--preset", "quick", "--out", str(out))
    assert result.returncode == 2 and "--force" in result.stderr
    assert (out / "keep.txt").read_text() == "mine"
