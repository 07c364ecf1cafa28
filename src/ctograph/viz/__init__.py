"""Views of a run (matplotlib). The simulation core never imports this package."""
