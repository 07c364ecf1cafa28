"""Data files shipped with the package, in ``ctograph/data``.

``table1.toml`` is the paper's Table 1 sweep (docs/model.md §8);
``paper_table1.csv`` its published means and standard deviations.
"""

from __future__ import annotations

__all__ = ["shipped_text"]


def shipped_text(name: str) -> str:
    """Text of the data file ``name`` shipped in ``ctograph/data``."""
    from importlib.resources import files

    return files("ctograph").joinpath("data", name).read_text()
