"""Synthetic data for the baseline tests (built here, no other horizon modules)."""

import numpy as np
import pytest


def ricker(t, f=0.06):
    """Ricker wavelet, peak frequency ``f`` in cycles per sample."""
    a = (np.pi * f * t) ** 2
    return (1.0 - 2.0 * a) * np.exp(-a)


@pytest.fixture
def dipping_section():
    """(80, 160) section: a reflector at 50 + 0.37 t plus a weaker one 40 samples below."""
    n_tr, n_s = 80, 160
    s = np.arange(n_s, dtype=np.float64)
    true = 50.0 + 0.37 * np.arange(n_tr)
    sec = ricker(s[None, :] - true[:, None]) + 0.6 * ricker(s[None, :] - true[:, None] - 40)
    return sec, true


@pytest.fixture
def dipping_volume():
    """(40, 30, 120) float32 volume of a dipping, gently curved plane (+ a second one)."""
    nil, nxl, ns = 40, 30, 120
    s = np.arange(ns, dtype=np.float64)
    i, j = np.meshgrid(np.arange(nil), np.arange(nxl), indexing="ij")
    true = 40.0 + 0.3 * i + 0.25 * j + 2.0 * np.sin(i / 8.0)
    vol = ricker(s[None, None, :] - true[..., None]) + 0.7 * ricker(
        s[None, None, :] - true[..., None] - 35
    )
    return vol.astype(np.float32), true


@pytest.fixture
def bright_line():
    """(60, 100) image of a bright curved line, row = true[col]."""
    h, w = 60, 100
    yy = np.mgrid[:h, :w][0]
    true = 20 + 0.2 * np.arange(w) + 5 * np.sin(np.arange(w) / 15)
    img = np.exp(-0.5 * ((yy - true[None, :]) / 1.5) ** 2)
    return img, true


@pytest.fixture
def moving_blob():
    """(20, 48, 48) stack of a Gaussian blob (sigma 1.5 px) moving on a curved path."""
    t_n, h, w = 20, 48, 48
    t = np.arange(t_n)
    ty = 12 + 1.1 * t + 2 * np.sin(t / 4)
    tx = 35 - 0.8 * t
    yy, xx = np.mgrid[:h, :w]
    st = np.stack([np.exp(-((yy - ty[k]) ** 2 + (xx - tx[k]) ** 2) / (2 * 1.5**2))
                   for k in range(t_n)])
    return st, np.column_stack([ty, tx])
