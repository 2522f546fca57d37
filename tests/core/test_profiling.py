"""Tests of pfnav.profiling: seconds and peak memory per stage."""

import time

import numpy as np
import pytest

from pfnav.errors import InputError
from pfnav.profiling import (
    StageProfile,
    StageRecord,
    current_rss_bytes,
    hwm_available,
    sampling_available,
    stage,
)

pytestmark = pytest.mark.skipif(not sampling_available(), reason="needs Linux /proc")
METHODS = ["sampling"] + (["hwm"] if hwm_available() else [])
MB = 1024 * 1024


def allocate_and_free(n_mb: int) -> float:
    """Write an n_mb array (every page touched), hold it ~30 ms, free it; its sum.

    Sizes here are >= 64 MB: glibc serves those by mmap and returns them on free. Smaller
    blocks may reuse heap pages still resident from earlier tests, which RSS cannot see
    (the module's documented limit).
    """
    a = np.ones(n_mb * MB // 8)
    time.sleep(0.03)
    total = float(a.sum())
    del a
    return total


@pytest.mark.parametrize("method", METHODS)
def test_a_200_mb_array_inside_a_stage_is_counted(method):
    with stage("alloc", method=method) as meter:
        assert allocate_and_free(200) == 200 * MB // 8
    r = meter.record
    assert isinstance(r, StageRecord) and r.method == method
    assert r.peak_mb >= 190
    assert r.peak_rss_mb >= r.start_rss_mb + 190
    assert r.seconds >= 0.03
    assert 0 < r.cpu_seconds == meter.cpu_seconds  # writing 200 MB is CPU work
    # freed inside the stage: the process is back near where it started
    assert current_rss_bytes() / MB < r.start_rss_mb + 100


@pytest.mark.parametrize("method", METHODS)
def test_memory_freed_before_a_stage_is_not_charged_to_it(method):
    allocate_and_free(300)
    with stage("small", method=method) as meter:
        allocate_and_free(64)
    assert 60 <= meter.peak_mb < 150


@pytest.mark.parametrize("method", METHODS)
def test_nested_stages_each_see_their_own_peak(method):
    with stage("outer", method=method) as outer:
        allocate_and_free(250)
        with stage("inner", method=method) as inner:
            allocate_and_free(80)
        allocate_and_free(64)
    assert 75 <= inner.peak_mb < 170
    assert outer.peak_mb >= 240  # the 150 MB before the inner stage's reset still counts
    assert outer.seconds >= inner.seconds


def test_record_is_set_when_the_stage_raises_and_is_frozen():
    with pytest.raises(RuntimeError, match="boom"):
        with stage("fails") as meter:
            raise RuntimeError("boom")
    assert meter.record.name == "fails" and meter.record.seconds >= 0
    with pytest.raises(AttributeError):
        meter.record.seconds = 1.0


def test_profile_collects_stages_in_order_and_logs_a_line_each():
    lines = []
    profile = StageProfile(log=lines.append)
    with profile.stage("data"):
        allocate_and_free(64)
    with profile.stage("solve"):
        time.sleep(0.02)
    summary = profile.summary()
    assert list(summary) == ["data", "solve"]
    assert summary["data"]["peak_mb"] >= 60
    assert summary["solve"]["seconds"] >= 0.02
    assert summary["solve"]["cpu_seconds"] < summary["solve"]["seconds"]  # it slept
    assert profile.total_seconds == pytest.approx(
        summary["data"]["seconds"] + summary["solve"]["seconds"]
    )
    assert profile.peak_rss_mb >= summary["data"]["peak_rss_mb"]
    assert len(lines) == 2 and lines[0].startswith("data: ") and "MB" in lines[0]
    with pytest.raises(InputError, match="stage 'data' was already recorded"):
        with profile.stage("data"):
            pass


def test_bad_arguments_raise():
    with pytest.raises(InputError, match="memory method 'psutil'"):
        with stage("x", method="psutil"):
            pass
    with pytest.raises(InputError, match="sampling interval 0"):
        with stage("x", method="sampling", interval=0):
            pass
    with stage("x") as meter:
        with pytest.raises(InputError, match="stage 'x' is still running"):
            meter.seconds  # noqa: B018
