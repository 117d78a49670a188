"""The core's diagnostics reach Python's logging (logger "meshmark") and a callback set instead."""

import logging

import numpy as np
import pytest


def _sphere(n=24):
    """A bumpy UV sphere: enough patches for the analysis to log its stages."""
    th, ph = np.meshgrid(np.linspace(0.1, np.pi - 0.1, n), np.linspace(0, 2 * np.pi, 2 * n, endpoint=False), indexing="ij")
    r = 1 + 0.15 * np.sin(5 * th) * np.cos(4 * ph)
    v = np.stack([r * np.sin(th) * np.cos(ph), r * np.sin(th) * np.sin(ph), r * np.cos(th)], -1).reshape(-1, 3)
    f = []
    for i in range(n - 1):
        for j in range(2 * n):
            a, b = i * 2 * n + j, i * 2 * n + (j + 1) % (2 * n)
            c, d = a + 2 * n, b + 2 * n
            f += [(a, c, b), (b, c, d)]
    return v.astype(np.float64), np.array(f, dtype=np.int64)


def _embed(mm):
    v, f = _sphere()
    try:
        mm.embed(v, f, nbits=4, seed=3, global_layer=False)
    except mm.CapacityError:
        pass  # the analysis before the refusal has logged


def test_messages_reach_the_meshmark_logger(mm, caplog):
    with caplog.at_level(logging.DEBUG, logger="meshmark"):
        _embed(mm)
    lines = [r.getMessage() for r in caplog.records if r.name == "meshmark"]
    assert any(m.startswith("time: ") for m in lines), lines[:5]
    assert all(r.levelno == logging.DEBUG for r in caplog.records if r.name == "meshmark")


def test_a_callback_replaces_the_logger_and_none_restores_it(mm, caplog):
    got = []
    mm.set_log_callback(got.append)
    try:
        with caplog.at_level(logging.DEBUG, logger="meshmark"):
            _embed(mm)
    finally:
        mm.set_log_callback(None)
    assert any(m.startswith("time: ") for m in got)
    assert not [r for r in caplog.records if r.name == "meshmark"]
    with pytest.raises(TypeError):
        mm.set_log_callback("not callable")
