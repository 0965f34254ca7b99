"""Benchmarks of the platform, kept out of the ``dacorl`` library (which imports none of them).

- :mod:`bench.navigation`: a navigation training iteration against its network-math floor;
- :mod:`bench.locomotion`: where a MuJoCo training iteration spends its time;
- :mod:`bench.logging_cost`: what logging a protocol=quick run through both sinks costs.

``python -m bench`` (``make bench``) runs them; see :mod:`bench.__main__`.
"""
