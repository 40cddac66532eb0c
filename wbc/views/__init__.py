"""Views of a run: meshcat scene, offline replay, live viewer, plots.

``scene`` (the meshcat scene), ``replay`` (offline ``replay.html``),
``server`` (the meshcat server process and its pipelined window), ``live``
(live viewer, live replay), ``plots`` (PNG plots). Views read runs through
:mod:`wbc.simulation.run_file` and never import :mod:`wbc.app`.
"""
