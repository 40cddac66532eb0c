"""Views of a run: meshcat scene, offline replay, live viewer, plots."""
