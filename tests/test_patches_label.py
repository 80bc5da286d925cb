"""``horizon._patches.label`` (the union-find kernel) against ``scipy.ndimage.label``
and a flood fill."""

import numpy as np
import pytest
from scipy import ndimage

from horizon import _patches as P


def _flood(mask):
    lab = np.zeros(mask.shape, np.int64)
    n = 0
    for start in zip(*np.nonzero(mask)):
        if lab[start]:
            continue
        n += 1
        stack = [start]
        lab[start] = n
        while stack:
            i, j = stack.pop()
            for a, b in ((i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)):
                if 0 <= a < mask.shape[0] and 0 <= b < mask.shape[1] and mask[a, b] \
                        and not lab[a, b]:
                    lab[a, b] = n
                    stack.append((a, b))
    return lab, n


@pytest.mark.parametrize("shape", [(16, 16), (1, 12), (12, 1), (31, 17)])
@pytest.mark.parametrize("fill", [0.0, 0.3, 0.6, 1.0])
def test_label_is_scipys(shape, fill):
    mask = np.random.default_rng(shape[0] + int(10 * fill)).random(shape) < fill
    lab, n = P.label(mask)
    ref, nref = ndimage.label(mask)
    assert n == nref
    assert np.array_equal(lab, ref)  # the same numbering: first point in C order
    flood, nf = _flood(mask)
    assert nf == n and np.array_equal(flood, lab)
