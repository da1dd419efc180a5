"""The ``powder generate`` and ``powder sample`` commands: their files (CONTRACT.md) and bad input
(one-line ValueError/OSError, nothing written), through a parser built with ``add_parser``."""

import argparse
import os

import h5py
import numpy as np
import pytest

from powder.cli import add_parser


def _run(argv):
    parser = argparse.ArgumentParser(prog="sph-slm")
    add_parser(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return args.func(args)


def test_generate_and_sample(tmp_path, capsys):
    bed, stl, png, parts = (str(tmp_path / n) for n in ("bed.h5", "bed.stl", "bed.png", "particles.h5"))
    rc = _run(["powder", "generate", "--psd", "uniform:17e-6:25e-6", "--bed", "0.3e-3,0.16e-3", "--layer",
               "0.04e-3", "--seed", "2", "--out", bed, "--stl", stl, "--png", png])
    out = capsys.readouterr().out
    assert rc == 0 and "phi_layer" in out
    assert all(os.path.getsize(p) > 0 for p in (bed, stl, png))
    with h5py.File(bed, "r") as f:
        centers, radii = f["centers"][()], f["radii"][()]
        assert centers.shape == (len(radii), 3)
        assert tuple(f.attrs["box"]) == (0.3e-3, 0.16e-3) and f.attrs["layer_height"] == 0.04e-3
        assert f.attrs["seed"] == 2 and f.attrs["psd"] == "uniform:17e-6:25e-6"
        phi = f.attrs["packing_fraction"]
    assert f"{phi:.4f}" in out
    assert np.all(centers[:, 2] + radii <= 0.04e-3)

    rc = _run(["powder", "sample", bed, "--dx", "2e-6", "--substrate", "0.02e-3", "--out", parts])
    out = capsys.readouterr().out
    assert rc == 0 and "volume error" in out
    with h5py.File(parts, "r") as f:
        grain = f["grain"][()]
        assert grain.dtype == np.int64 and f.attrs["dx"] == 2e-6
        assert f["position"].shape == (len(grain), 3) and f["mass"].shape == (len(grain),)
        assert np.sum(grain == -1) == 150 * 80 * 10
        assert set(np.unique(grain[grain >= 0])) <= set(range(len(radii)))
        assert np.allclose(f["mass"][()], 8020.0 * 8e-18)


def test_sample_default_output_and_hcp(tmp_path, capsys):
    bed = str(tmp_path / "layer.h5")
    assert _run(["powder", "generate", "--bed", "0.2e-3,0.2e-3", "--out", bed, "--walls", "--no-relax"]) == 0
    assert _run(["powder", "sample", bed, "--dx", "3e-6", "--lattice", "hcp", "--density", "7900"]) == 0
    out = str(tmp_path / "layer_particles.h5")
    with h5py.File(out, "r") as f:
        assert f.attrs["lattice"] == "hcp" and f.attrs["density"] == 7900.0
    capsys.readouterr()


@pytest.mark.parametrize("argv, words", [
    (["--psd", "mono:-25e-6"], ["mono:-2.5e-05", "D"]),
    (["--psd", "uniform:25e-6:17e-6"], ["DMIN", "DMAX"]),
    (["--layer", "10e-6"], ["layer_height", "smallest"]),
    (["--bed", "0.5e-3,30e-6"], ["box", "too small"]),
    (["--bed", "0.5e-3"], ["--bed"]),
    (["--psd", "missing.csv"], ["missing.csv"]),
    (["--psd", "BAD_CSV"], ["bad.csv"]),
    (["--seed", "-3"], ["--seed"]),
    (["--png", "picture.jpg"], ["--png", "picture.jpg"]),
])
def test_generate_bad_input(tmp_path, monkeypatch, argv, words):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "bad.csv").write_text("d,c\n1e-5,0\n2e-5,oops\n")
    argv = [a.replace("BAD_CSV", "bad.csv") for a in argv]
    with pytest.raises((ValueError, OSError)) as info:
        _run(["powder", "generate", "--out", "bed.h5", *argv])
    message = str(info.value)
    assert "\n" not in message
    for word in words:
        assert word in message
    assert sorted(os.listdir(tmp_path)) == ["bad.csv"]  # nothing written


@pytest.mark.parametrize("argv, words", [
    (["missing.h5", "--dx", "2.5e-6"], ["missing.h5"]),
    (["bed.h5", "--dx", "3e-6"], ["dx", "divide"]),
    (["bed.h5", "--dx=-1e-6"], ["--dx"]),
    (["bed.h5", "--dx", "2.5e-6", "--density", "0"], ["--density"]),
    (["bed.h5", "--dx", "2.5e-6", "--out", "nofolder/p.h5"], ["nofolder"]),
    (["bed.h5", "--dx", "2.5e-6", "--substrate-mesh", "nothing.stl"], ["nothing.stl"]),
])
def test_sample_bad_input(tmp_path, monkeypatch, capsys, argv, words):
    monkeypatch.chdir(tmp_path)
    assert _run(["powder", "generate", "--out", "bed.h5", "--no-relax"]) == 0
    capsys.readouterr()
    with pytest.raises((ValueError, OSError)) as info:
        _run(["powder", "sample", *argv])
    message = str(info.value)
    assert "\n" not in message
    for word in words:
        assert word in message
    assert sorted(os.listdir(tmp_path)) == ["bed.h5"]


def test_top_level_cli_exit_code(tmp_path, monkeypatch, capsys):
    # Through the project's sph-slm entry point: bad input exits 2 with one line on stderr.
    cli = pytest.importorskip("scenarios.cli")
    monkeypatch.chdir(tmp_path)
    assert cli.main(["powder", "generate", "--psd", "uniform:3e-5:2e-5"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "DMIN" in err[0]
    assert os.listdir(tmp_path) == []
