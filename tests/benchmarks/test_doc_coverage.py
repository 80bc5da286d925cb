"""Every public name carries numpydoc sections (benchmarks/doc_coverage.py)."""

from __future__ import annotations

from benchmarks import doc_coverage


def test_every_public_name_has_numpydoc():
    names = doc_coverage._public_names()
    assert len(names) > 100  # the walk really found the public API
    bad = doc_coverage.main([])
    assert not bad, f"public names lacking numpydoc sections: {bad}"


def test_checker_flags_a_missing_section():
    def f(x: float) -> float:
        """Twice ``x``."""
        return 2 * x

    def g(x: float) -> float:
        """Twice ``x``.

        Parameters
        ----------
        x : float
            A value.

        Returns
        -------
        float
            ``2 x``.
        """
        return 2 * x

    assert doc_coverage.check(f) == ["no Parameters", "no Returns"]
    assert doc_coverage.check(g) == []
