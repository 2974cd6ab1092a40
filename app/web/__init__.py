"""The browser application (viser): the simulator page, the null-space explorer, the benchmark.

Only this package imports viser. Modules: ``server`` (``nso-sim serve``), ``session`` (one view
and its loop), ``simloop`` (the real-time simulation side of a session), ``explorer`` (the
kinematic explorer), ``scene`` / ``overlays`` / ``panels`` (what is drawn), ``geometry`` and
``smoothing`` (pure helpers), ``inputs`` (the locked state callbacks write), ``wsclient`` (a
protocol-level client) and ``bench`` (``nso-sim bench web``).
"""
