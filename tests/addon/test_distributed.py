"""One frame across a Dask cluster (addon/distributed.py): `build.py render --dask` on a
LocalCluster of two worker processes, each running the bpy module, against the same render in
one process."""
from pathlib import Path

import numpy as np
import pytest

import blender_render as br
from addon import distributed, headless

distributed_pkg = pytest.importorskip("distributed")
ROOT = Path(__file__).resolve().parents[2]
CORNELL = str(ROOT / "blend_scenes" / "cornell_box.blend")


@pytest.fixture(scope="module")
def cluster():
    with distributed.without_blender_paths():   # worker processes must import the bpy module
        c = distributed_pkg.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                         dashboard_address=None)
    with c:
        yield c


def render(tmp_path, name, flags, address=None):
    out = tmp_path / f"{name}.exr"
    argv = [CORNELL, "-o", str(out), *flags] + (["--dask", address, "--bands", "5"] if address else [])
    assert headless.main(argv) == 0
    from addon import engine
    return br.read_multilayer(out), dict(engine.LAST_STATS)


@pytest.mark.parametrize("method", ["lightcuts", "mdlc"])
def test01_two_workers_equal_one_process_bit_for_bit(cluster, tmp_path, method):
    """5 bands over 2 workers, indirect light and (mdlc) 4 samples per pixel, (lightcuts) edge
    samples: every pass of the stitched EXR equals the one-process render's exactly (a band
    shades the centres of a ring of pixels around itself for its border's edge test); each worker
    builds the lights at most once (its Blender process keeps them between bands, and between
    these two tests: the light set does not depend on the method or spp). The edge budget is off:
    a budget that binds is each band's own (this 40×36 frame is a quarter edges)."""
    flags = ["--resolution", "40x36", "--method", method, "--lights", "1500", "--indirect",
             "--vpls", "1500", "--threads", "1"] + (["--spp", "4"] if method == "mdlc" else
                                                    ["--edge-budget", "0"])
    alone, _ = render(tmp_path, "alone", flags)
    spread, stats = render(tmp_path, "dask", flags, cluster.scheduler_address)
    assert stats["dask"]["bands"] == 5 and stats["pixels"] == 40 * 36
    assert stats["dask"]["lights_built_on_bands"] <= 2
    assert alone.keys() == spread.keys()
    for name, image in alone.items():
        assert np.array_equal(image, spread[name]), f"{name} differs"
    assert max(float(v.max()) for k, v in alone.items() if k.endswith("Combined")) > 0


def test02_mrcs_runs_as_one_task(cluster, tmp_path):
    flags = ["--resolution", "32x32", "--method", "mrcs", "--lights", "1000", "--no-indirect",
             "--rows", "64", "--columns", "128", "--threads", "1"]
    alone, _ = render(tmp_path, "alone", flags)
    spread, stats = render(tmp_path, "dask", flags, cluster.scheduler_address)
    assert stats["dask"]["bands"] == 1
    for name, image in alone.items():
        assert np.array_equal(image, spread[name]), f"{name} differs"


def test03_bands_and_worker_flags():
    assert distributed.bands_of((0, 0, 10, 9), 3) == [(0, 6, 10, 9), (0, 3, 10, 6), (0, 0, 10, 3)]
    assert distributed.bands_of((2, 1, 5, 3), 8) == [(2, 2, 5, 3), (2, 1, 5, 2)]
    argv = ["s.blend", "-o", "x.exr", "--indirect", "--dask=tcp://h:1", "--bands", "4", "--spp", "2"]
    assert distributed.worker_flags(argv, "s.blend") == ["--indirect", "--spp", "2"]
