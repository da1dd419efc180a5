"""Shared fixtures: the devices to test on (cpu, and cuda:0 where a GPU exists)."""

from __future__ import annotations

import pytest
import warp as wp

from warp_sph.runtime import init_warp

init_warp()

DEVICES = ["cpu"] + (["cuda:0"] if wp.get_cuda_device_count() > 0 else [])


@pytest.fixture(params=DEVICES)
def device(request):
    """Each test that takes ``device`` runs once per available Warp device."""
    with wp.ScopedDevice(request.param):
        yield request.param
